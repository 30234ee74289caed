// Scalar math used by core, in one namespace for floating and fixed point alike.
#pragma once

#include <bit>
#include <cmath>
#include <concepts>
#include <cstdint>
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
// log x without a library call, for loops over arrays (branch-free: the compiler vectorises
// them): x = 2^e m with m in [√½, √2), log m = 2 atanh s with s = (m - 1) / (m + 1), |s| ≤
// 0.1716, by its series to s^9 (truncation below 3e-9). In float it is within 2e-7 + 2^-22
// |log x| of log x for normal x > 0 (tested); +0 and subnormals give a finite value at or below
// log of the smallest normal float (so x log x is 0 for x = 0). Only for x ≥ +0 (-0, inf and
// NaN give meaningless finite values). double: std::log.
template <std::floating_point S>
[[nodiscard]] inline S log_series(S x) noexcept {
    if constexpr (std::is_same_v<S, float>) {
        constexpr std::uint32_t kSqrtHalf = 0x3f3504f3u;  // √½'s bits
        const std::uint32_t off = std::bit_cast<std::uint32_t>(x) - kSqrtHalf;
        const int e = static_cast<std::int32_t>(off) >> 23;  // arithmetic shift (C++20)
        const float m = std::bit_cast<float>((off & 0x007fffffu) + kSqrtHalf);
        const float s = (m - 1.f) / (m + 1.f), s2 = s * s;
        const float series =
            s * (2.f + s2 * (2.f / 3 + s2 * (2.f / 5 + s2 * (2.f / 7 + s2 * (2.f / 9)))));
        return static_cast<float>(e) * std::numbers::ln2_v<float> + series;
    } else {
        return std::log(x);
    }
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
