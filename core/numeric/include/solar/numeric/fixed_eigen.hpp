// Eigen's NumTraits for the fixed-point formats, so that Eigen vectors and matrices hold them.
#pragma once

#include <Eigen/Core>

#include "solar/numeric/fixed.hpp"

namespace Eigen {
template <class Rep, int Frac>
struct NumTraits<solar::num::Fixed<Rep, Frac>> : GenericNumTraits<solar::num::Fixed<Rep, Frac>> {
    using T = solar::num::Fixed<Rep, Frac>;
    using Real = T;
    using NonInteger = T;
    using Literal = T;
    using Nested = T;
    enum {
        IsComplex = 0,
        IsInteger = 0,
        IsSigned = T::kSigned ? 1 : 0,
        RequireInitialization = 0,
        ReadCost = 1,
        AddCost = 1,
        MulCost = 4,  // a wide product and a rounding shift
    };
    static constexpr T epsilon() noexcept { return T::ulp(); }
    static constexpr T dummy_precision() noexcept { return T::ulp(); }
    static constexpr T highest() noexcept { return T::max(); }
    static constexpr T lowest() noexcept { return T::lowest(); }
    static constexpr int digits10() noexcept { return std::numeric_limits<T>::digits10; }
};
}  // namespace Eigen
