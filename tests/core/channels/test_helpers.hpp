// Shared types and sweeps for the channel tests: scalar x channel-count matrix.
#pragma once

#include <gtest/gtest.h>

#include <ostream>
#include <solar/channels/channels.hpp>

namespace solar::num {
// Failure messages print fixed-point values as their decimal value.
template <class R, int F>
std::ostream& operator<<(std::ostream& os, Fixed<R, F> x) {
    return os << static_cast<double>(x);
}
}  // namespace solar::num

namespace solar::channels::test {

template <class S, int N>
struct Config {
    using Scalar = S;
    static constexpr int kN = N;
    using Linear = LinearLayout<S, N>;
    using Modular = ModularLayout<S, N>;
    using Cos2 = Encoder<Cos2Basis, Linear>;
    using Cos2Modular = Encoder<Cos2Basis, Modular>;
    // Round-trip tolerance in channel spacings (issue [1]): float 1e-5, double 1e-12.
    static constexpr double kRoundTripSpacings = std::is_same_v<S, float> ? 1e-5 : 1e-12;
    static constexpr double kSumTol = std::is_same_v<S, float> ? 2e-6 : 1e-14;
};

// Floating point; the fixed-point formats have their own bounds (test_fixed_channels.cpp).
using Configs = ::testing::Types<Config<float, 7>, Config<float, 15>, Config<float, 31>,
                                 Config<double, 7>, Config<double, 15>, Config<double, 31>>;

// Evenly spaced values over [lo, hi], both ends included.
template <class S, class F>
void sweep(S lo, S hi, int steps, F&& f) {
    for (int i = 0; i <= steps; ++i) {
        const S x = i == steps ? hi : lo + (hi - lo) * static_cast<S>(i) / static_cast<S>(steps);
        f(x);
    }
}

}  // namespace solar::channels::test
