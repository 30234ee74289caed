// Scalar math used by core, in one namespace for floating and fixed point alike.
#pragma once

#include <cmath>
#include <concepts>
#include <limits>
#include <numbers>

#include "solar/numeric/fixed_math.hpp"

namespace solar::num {

// The scalar types core is instantiated with: float, double, and the fixed-point formats of
// fixed.hpp (whose functions are in fixed_math.hpp).
template <class S>
concept Real = std::floating_point<S> || is_fixed_v<S>;

// Where a sum of many values of S is kept (a cell's pixels, a row, the whole grid): S itself for
// floating point, q31_32 for q16_16 (31 integer bits: 8 million pixels of 255 do not saturate
// it, at a finer resolution).
template <Real S>
struct WideOf {
    static_assert(std::floating_point<S>, "name the wider format this fixed-point one sums in");
    using type = S;
};
template <>
struct WideOf<q16_16> {
    using type = q31_32;
};
template <Real S>
using Wide = typename WideOf<S>::type;

template <Real S>
inline constexpr S kPi = [] {
    if constexpr (std::floating_point<S>)
        return std::numbers::pi_v<S>;
    else
        return S{std::numbers::pi};
}();

template <std::floating_point S>
[[nodiscard]] inline bool is_finite(S x) noexcept {
    return std::isfinite(x);
}
template <std::floating_point S>
[[nodiscard]] inline S sqrt(S x) noexcept {
    return std::sqrt(x);
}
template <std::floating_point S>
[[nodiscard]] inline S cos(S x) noexcept {
    return std::cos(x);
}
template <std::floating_point S>
[[nodiscard]] inline S sin(S x) noexcept {
    return std::sin(x);
}
template <std::floating_point S>
[[nodiscard]] inline S atan2(S y, S x) noexcept {
    return std::atan2(y, x);
}
template <std::floating_point S>
[[nodiscard]] inline S exp(S x) noexcept {
    return std::exp(x);
}
template <std::floating_point S>
[[nodiscard]] inline S log(S x) noexcept {
    return std::log(x);
}
template <std::floating_point S>
[[nodiscard]] inline S floor(S x) noexcept {
    return std::floor(x);
}
template <std::floating_point S>
[[nodiscard]] inline S abs(S x) noexcept {
    return std::fabs(x);
}
template <std::floating_point S>
[[nodiscard]] inline S pow(S x, S y) noexcept {
    return std::pow(x, y);
}
// Rounds half away from zero, like std::round, returned as an int for indexing.
template <std::floating_point S>
[[nodiscard]] inline int round_to_int(S x) noexcept {
    return static_cast<int>(std::lround(x));
}
// x mod m in [0, m) for m > 0, also for negative x.
template <std::floating_point S>
[[nodiscard]] inline S wrap(S x, S m) noexcept {
    S r = std::fmod(x, m);
    if (r < S{0}) r += m;
    return r >= m ? S{0} : r;  // fmod rounding can land exactly on m
}

}  // namespace solar::num
