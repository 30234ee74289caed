// The scalar functions of math.hpp for fixed-point formats: integer square roots, and sin, cos,
// atan2, log and exp from 257-entry tables with linear interpolation (error bounds below).
#pragma once

#include <array>
#include <cstdint>
#include <numbers>

#include "solar/numeric/fixed.hpp"

namespace solar::num {

namespace fx {

// Double-precision series for building the tables at compile time (the same constants on
// every compiler and CPU; no libm at run time).
[[nodiscard]] constexpr double cx_sqrt(double x) noexcept {
    if (!(x > 0)) return 0;
    double r = x > 1 ? x : 1;
    for (int i = 0; i < 200; ++i) {
        const double n = 0.5 * (r + x / r);
        if (n == r) break;
        r = n;
    }
    return r;
}
[[nodiscard]] constexpr double cx_sin(double x) noexcept {  // |x| <= pi/2
    double term = x, sum = x;
    for (int k = 1; k < 30; ++k) {
        term *= -x * x / ((2 * k) * (2 * k + 1));
        sum += term;
    }
    return sum;
}
[[nodiscard]] constexpr double cx_atan(double x) noexcept {  // 0 <= x <= 1
    // Two halvings of the angle bring x below 0.2; then the series converges fast.
    const double x1 = x / (1 + cx_sqrt(1 + x * x));
    const double x2 = x1 / (1 + cx_sqrt(1 + x1 * x1));
    double term = x2, sum = x2;
    for (int k = 1; k < 40; ++k) {
        term *= -x2 * x2;
        sum += term / (2 * k + 1);
    }
    return 4 * sum;
}
[[nodiscard]] constexpr double cx_ln(double y) noexcept {  // 1 <= y <= 2
    const double z = (y - 1) / (y + 1);
    double term = z, sum = z;
    for (int k = 1; k < 60; ++k) {
        term *= z * z;
        sum += term / (2 * k + 1);
    }
    return 2 * sum;
}
[[nodiscard]] constexpr double cx_exp(double x) noexcept {  // |x| <= 1
    double term = 1, sum = 1;
    for (int k = 1; k < 40; ++k) {
        term *= x / k;
        sum += term;
    }
    return sum;
}

inline constexpr int kTableBits = 8;  // 256 intervals, 257 entries
inline constexpr int kTableSize = (1 << kTableBits) + 1;
using Table = std::array<std::uint32_t, kTableSize>;

template <class F>
[[nodiscard]] constexpr Table make_table(F f, double scale) noexcept {
    Table t{};
    for (int i = 0; i < kTableSize; ++i)
        t[static_cast<std::size_t>(i)] = static_cast<std::uint32_t>(f(i / 256.0) * scale + 0.5);
    return t;
}

// sin(x · π/2) for x in [0, 1], Q1.31. Interpolation error ≤ (π/512)²/8 = 4.71e-6 (< 4.8e-6 with
// rounding).
inline constexpr Table kSin =
    make_table([](double x) { return cx_sin(x * std::numbers::pi / 2); }, pow2(31));
// atan(x) for x in [0, 1], Q0.32. Interpolation error ≤ 0.65 · (1/256)²/8 = 1.3e-6.
inline constexpr Table kAtan = make_table([](double x) { return cx_atan(x); }, pow2(32));
// log2(1 + x) for x in [0, 1], Q1.31. Interpolation error ≤ (1/256)²/(8 ln 2) = 2.8e-6.
inline constexpr Table kLog2 =
    make_table([](double x) { return cx_ln(1 + x) / std::numbers::ln2; }, pow2(31));
// 2^x for x in [0, 1], Q2.30. Interpolation error ≤ 2 (ln 2)² (1/256)²/8 = 1.83e-6 (relative
// error ≤ 0.92e-6 of 2^x, which is at least 1).
inline constexpr Table kExp2 =
    make_table([](double x) { return cx_exp(x * std::numbers::ln2); }, pow2(30));

// Table t at position p (Q0.32: index in the top 8 bits, 24 bits between entries), rounded
// linear interpolation. p may be 2^32 (the last entry) when passed as a 64-bit value.
[[nodiscard]] constexpr std::uint64_t lerp(const Table& t, std::uint64_t p) noexcept {
    const std::uint64_t i = p >> 24, f = p & 0xffffffu;
    if (i >= 256) return t[256];
    const std::uint64_t a = t[static_cast<std::size_t>(i)], b = t[static_cast<std::size_t>(i + 1)];
    return a + (((b - a) * f + (std::uint64_t{1} << 23)) >> 24);
}

// floor(√n) of a 64-bit integer: 32 steps of the bit-by-bit method.
[[nodiscard]] constexpr std::uint64_t isqrt_floor(std::uint64_t x) noexcept {
    std::uint64_t res = 0, bit = std::uint64_t{1} << 62;
    while (bit > x) bit >>= 2;
    while (bit != 0) {
        if (x >= res + bit) {
            x -= res + bit;
            res = (res >> 1) + bit;
        } else {
            res >>= 1;
        }
        bit >>= 2;
    }
    return res;
}

// √n rounded to nearest (round up iff n - r² > r for r = floor(√n)).
[[nodiscard]] constexpr std::uint64_t isqrt_round(U128 n) noexcept {
    if (n.hi == 0) {
        const std::uint64_t r = isqrt_floor(n.lo);
        return n.lo - r * r > r ? r + 1 : r;
    }
    U128 x = n, res{}, bit = shl(U128{0, 1}, 126);
    while (less(x, bit)) bit = shr(bit, 2);
    while (!is_zero(bit)) {
        const U128 t = add(res, bit);
        if (!less(x, t)) {
            x = sub(x, t);
            res = add(shr(res, 1), bit);
        } else {
            res = shr(res, 1);
        }
        bit = shr(bit, 2);
    }
    return less(res, x) ? res.lo + 1 : res.lo;
}

using Q62 = Fixed<std::uint64_t, 62>;  // constants in [0, 4)
inline constexpr Q62 kLn2{std::numbers::ln2};
inline constexpr Q62 kInvLn2{1 / std::numbers::ln2};
inline constexpr std::int64_t kPiQ32 = 13493037705;                // π · 2^32, rounded
inline constexpr std::int64_t kHalfPiQ32 = 6746518852;             // π/2 · 2^32, rounded
inline constexpr std::uint64_t kInv2PiQ64 = 2935890503282001226u;  // 2^64 / (2π), rounded

// The phase of x radians in turns · 2^32 (mod one turn).
template <class T>
[[nodiscard]] constexpr std::uint32_t phase_q32(T x) noexcept {
    const q31_32 r{x};
    const U128 p = mul_u64(magnitude(r.raw()), kInv2PiQ64);
    // turns · 2^32 = raw · (1/2π) = p · 2^-64: the low 32 bits of p.hi, rounded by p.lo.
    std::uint32_t ph = static_cast<std::uint32_t>(p.hi) + (p.lo >> 63 ? 1u : 0u);
    return r.raw() < 0 ? 0u - ph : ph;
}
// sin of a phase (turns · 2^32) as Q1.31.
[[nodiscard]] constexpr std::int64_t sin_phase(std::uint32_t ph) noexcept {
    const std::uint32_t quadrant = ph >> 30;
    std::uint64_t r = ph & 0x3fffffffu;                   // 30 bits within the quadrant
    if (quadrant & 1u) r = (std::uint64_t{1} << 30) - r;  // mirrored: r in (0, 2^30]
    const std::int64_t v = static_cast<std::int64_t>(lerp(kSin, r << 2));
    return quadrant >= 2 ? -v : v;
}

}  // namespace fx

template <class R, int F>
[[nodiscard]] constexpr bool is_finite(Fixed<R, F>) noexcept {
    return true;
}
template <class R, int F>
[[nodiscard]] constexpr Fixed<R, F> abs(Fixed<R, F> x) noexcept {
    return x < Fixed<R, F>{} ? -x : x;
}
template <class R, int F>
[[nodiscard]] constexpr Fixed<R, F> floor(Fixed<R, F> x) noexcept {
    if constexpr (F == 0) {
        return x;
    } else {
        using U = std::make_unsigned_t<R>;
        const U mask = static_cast<U>(~((U{1} << F) - 1u));
        return Fixed<R, F>::from_raw(static_cast<R>(static_cast<U>(x.raw()) & mask));
    }
}
// Rounds half away from zero, like std::lround; clamped to the range of int.
template <class R, int F>
[[nodiscard]] constexpr int round_to_int(Fixed<R, F> x) noexcept {
    const std::uint64_t m = fx::magnitude(x.raw());
    std::uint64_t r = m;
    if constexpr (F > 0) r = (m >> F) + ((m >> (F - 1)) & 1u);
    constexpr std::uint64_t kMax = 2147483647u;
    if (fx::negative(x.raw())) return r > kMax ? -2147483647 - 1 : -static_cast<int>(r);
    return r > kMax ? 2147483647 : static_cast<int>(r);
}
// x mod m in [0, m) for m > 0 (exact).
template <class R, int F>
[[nodiscard]] constexpr Fixed<R, F> wrap(Fixed<R, F> x, Fixed<R, F> m) noexcept {
    if (!(m > Fixed<R, F>{})) return Fixed<R, F>{};
    R r = static_cast<R>(x.raw() % m.raw());
    if (fx::negative(r)) r = static_cast<R>(r + m.raw());
    return Fixed<R, F>::from_raw(r);
}
// √x rounded to nearest (error ≤ ½ ulp); 0 for x ≤ 0.
template <class R, int F>
[[nodiscard]] constexpr Fixed<R, F> sqrt(Fixed<R, F> x) noexcept {
    if (!(x > Fixed<R, F>{})) return Fixed<R, F>{};
    const std::uint64_t r = fx::isqrt_round(fx::shl(fx::U128{0, fx::magnitude(x.raw())}, F));
    return Fixed<R, F>::from_raw(fx::saturate<R>(false, fx::U128{0, r}));
}
// sin and cos: error ≤ 4.8e-6 + ½ ulp of the format (table interpolation, then rounding).
template <class R, int F>
[[nodiscard]] constexpr Fixed<R, F> sin(Fixed<R, F> x) noexcept {
    return Fixed<R, F>{Fixed<std::int64_t, 31>::from_raw(fx::sin_phase(fx::phase_q32(x)))};
}
template <class R, int F>
[[nodiscard]] constexpr Fixed<R, F> cos(Fixed<R, F> x) noexcept {
    return Fixed<R, F>{
        Fixed<std::int64_t, 31>::from_raw(fx::sin_phase(fx::phase_q32(x) + (1u << 30)))};
}
// atan2 in (-π, π]: error ≤ 1.3e-6 + ½ ulp; atan2(0, 0) = 0.
template <class R, int F>
[[nodiscard]] constexpr Fixed<R, F> atan2(Fixed<R, F> y, Fixed<R, F> x) noexcept {
    const std::uint64_t ay = fx::magnitude(y.raw()), ax = fx::magnitude(x.raw());
    if (ay == 0 && ax == 0) return Fixed<R, F>{};
    const bool steep = ay > ax;
    const std::uint64_t n = steep ? ax : ay, d = steep ? ay : ax;
    // t = n / d in Q0.32 (at most 2^32)
    std::uint64_t t = 0;
    if (n < (std::uint64_t{1} << 32)) {
        const std::uint64_t nn = n << 32, r = nn % d;
        t = nn / d + (r >= d - r ? 1u : 0u);  // rounded without n << 32 + d / 2 overflowing
    } else
        t = fx::div_u128(fx::shl(fx::U128{0, n}, 32), d, true).lo;
    std::int64_t a = static_cast<std::int64_t>(fx::lerp(fx::kAtan, t));
    if (steep) a = fx::kHalfPiQ32 - a;
    if (fx::negative(x.raw())) a = fx::kPiQ32 - a;
    if (fx::negative(y.raw())) a = -a;
    return Fixed<R, F>{q31_32::from_raw(a)};
}
// Natural logarithm: error ≤ 2e-6 + ½ ulp; x ≤ 0 gives the lowest value (the format's -∞).
template <class R, int F>
[[nodiscard]] constexpr Fixed<R, F> log(Fixed<R, F> x) noexcept {
    if (!(x > Fixed<R, F>{})) return Fixed<R, F>::lowest();
    const std::uint64_t m = fx::magnitude(x.raw());
    int lead = 63;
    while (!((m >> lead) & 1u)) --lead;
    const std::uint64_t n = m << (63 - lead);   // leading one at bit 63
    const std::uint64_t frac = (n << 1) >> 32;  // the 32 bits after it: Q0.32 of [0, 1)
    const std::int64_t log2_frac = static_cast<std::int64_t>(fx::lerp(fx::kLog2, frac));  // Q1.31
    const std::int64_t log2_q32 =
        static_cast<std::int64_t>(lead - F) * (std::int64_t{1} << 32) + log2_frac * 2;
    return mul<Fixed<R, F>>(q31_32::from_raw(log2_q32), fx::kLn2);
}
namespace fx {
// e^x from x in Q31.32, into the format Out (relative error ≤ 1e-6, then rounded once).
template <class Out>
[[nodiscard]] constexpr Out exp_q32(q31_32 x) noexcept {
    const q31_32 t = mul<q31_32>(x, kInvLn2);  // x / ln 2
    const std::int64_t n = t.raw() >> 32;      // floor
    const std::uint64_t f = static_cast<std::uint64_t>(t.raw()) & 0xffffffffu;
    const std::uint64_t v = lerp(kExp2, f);       // 2^f, Q2.30 in [1, 2]
    const std::int64_t up = n + Out::kFrac - 30;  // result raw = v · 2^up
    if (up >= 64 - 2) return Out::max();
    if (up < -40) return Out{};
    return Out::from_raw(
        saturate<typename Out::rep>(false, shift_round(U128{0, v}, static_cast<int>(-up))));
}
}  // namespace fx

// e^x: relative error ≤ 1e-6, then rounded (½ ulp); saturates at the top of the format.
template <class R, int F>
[[nodiscard]] constexpr Fixed<R, F> exp(Fixed<R, F> x) noexcept {
    return fx::exp_q32<Fixed<R, F>>(q31_32{x});
}
// x^y = e^(y log x) for x > 0, 0 for x ≤ 0, and 1 for y = 0.
template <class R, int F>
[[nodiscard]] constexpr Fixed<R, F> pow(Fixed<R, F> x, Fixed<R, F> y) noexcept {
    if (y == Fixed<R, F>{}) return Fixed<R, F>{1};
    if (!(x > Fixed<R, F>{})) return Fixed<R, F>{};
    return fx::exp_q32<Fixed<R, F>>(mul<q31_32>(q31_32{y}, log(q31_32{x})));
}

}  // namespace solar::num
