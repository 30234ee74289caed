// Fixed-point scalars: Q formats in integers only, rounding to nearest and saturating.
#pragma once

#include <bit>
#include <concepts>
#include <cstdint>
#include <limits>
#include <type_traits>

namespace solar::num {

// Fixed<Rep, Frac> holds the value raw · 2^-Frac in the integer Rep (8 to 64 bits, signed or
// not). Every operation is integer arithmetic with the same result on every CPU:
// - rounding: to nearest, ties away from zero (on the magnitude, so negation commutes with it);
// - saturation: results beyond the range clamp to its ends (no wrap-around); an unsigned
//   format clamps negative results to 0; division by zero gives the end of the range in the
//   dividend's direction (0 / 0 gives 0);
// - products and quotients are formed exactly in a wider integer (64 bits, or 128 bits built
//   from 32-bit halves where 64 do not hold them) and rounded once;
// - from double: rounded once; NaN gives 0 and ±infinity the ends of the range. There is no
//   NaN and no infinity in a fixed format: is_finite is always true.
// The formats core uses are named below (q15, uq2_14, q16_16, q31_32, uq8_56), each with its
// bits, range and resolution.
template <class Rep, int Frac>
class Fixed;

template <class T>
struct is_fixed : std::false_type {};
template <class Rep, int Frac>
struct is_fixed<Fixed<Rep, Frac>> : std::true_type {};
template <class T>
inline constexpr bool is_fixed_v = is_fixed<T>::value;

namespace fx {

// 2^e as a double, exactly, for |e| <= 1000.
[[nodiscard]] constexpr double pow2(int e) noexcept {
    double r = 1;
    for (; e > 0; --e) r *= 2;
    for (; e < 0; ++e) r /= 2;
    return r;
}

// An unsigned 128-bit integer as two halves: enough for every product and shifted dividend
// of two 64-bit formats. Built from 64-bit operations only (32-bit targets have no __int128).
struct U128 {
    std::uint64_t hi = 0, lo = 0;
};

[[nodiscard]] constexpr U128 mul_u64(std::uint64_t a, std::uint64_t b) noexcept {
    const std::uint64_t a0 = a & 0xffffffffu, a1 = a >> 32, b0 = b & 0xffffffffu, b1 = b >> 32;
    const std::uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    const std::uint64_t mid = (p00 >> 32) + (p01 & 0xffffffffu) + (p10 & 0xffffffffu);
    return {p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32), (mid << 32) | (p00 & 0xffffffffu)};
}
[[nodiscard]] constexpr U128 shl(U128 x, int s) noexcept {
    if (s <= 0) return x;
    if (s >= 128) return {};
    if (s >= 64) return {x.lo << (s - 64), 0};
    return {(x.hi << s) | (x.lo >> (64 - s)), x.lo << s};
}
[[nodiscard]] constexpr U128 shr(U128 x, int s) noexcept {
    if (s <= 0) return x;
    if (s >= 128) return {};
    if (s >= 64) return {0, x.hi >> (s - 64)};
    return {x.hi >> s, (x.lo >> s) | (x.hi << (64 - s))};
}
[[nodiscard]] constexpr U128 add(U128 a, U128 b) noexcept {
    const std::uint64_t lo = a.lo + b.lo;
    return {a.hi + b.hi + (lo < a.lo ? 1u : 0u), lo};
}
[[nodiscard]] constexpr U128 sub(U128 a, U128 b) noexcept {
    return {a.hi - b.hi - (a.lo < b.lo ? 1u : 0u), a.lo - b.lo};
}
[[nodiscard]] constexpr bool less(U128 a, U128 b) noexcept {
    return a.hi < b.hi || (a.hi == b.hi && a.lo < b.lo);
}
[[nodiscard]] constexpr bool is_zero(U128 a) noexcept {
    return a.hi == 0 && a.lo == 0;
}
// Bits needed to hold x (0 for 0).
[[nodiscard]] constexpr int bit_width(U128 x) noexcept {
    int n = 0;
    std::uint64_t w = x.hi ? x.hi : x.lo;
    while (w) ++n, w >>= 1;
    return x.hi ? n + 64 : n;
}

// x · 2^-s rounded to nearest, ties away (x is a magnitude); s may be negative (a left shift).
[[nodiscard]] constexpr U128 shift_round(U128 x, int s) noexcept {
    if (s <= 0) return shl(x, -s);
    if (s > 128) return {};
    const U128 half = shl(U128{0, 1}, s - 1);
    // x + half cannot overflow for the magnitudes formed here (at most 127 bits).
    return shr(add(x, half), s);
}

// n / d (magnitudes, d > 0) rounded to nearest, ties away, or truncated, by shift and subtract
// from n's highest set bit: exact, any CPU (what a 32-bit core runs for a dividend over 64 bits).
[[nodiscard]] constexpr U128 div_u128_shift(U128 n, std::uint64_t d, bool round) noexcept {
    U128 q{}, r{};
    const int top = n.hi ? 127 - std::countl_zero(n.hi) : 63 - std::countl_zero(n.lo | 1u);
    for (int i = top; i >= 0; --i) {
        r = shl(r, 1);
        r.lo |= (shr(n, i).lo & 1u);
        if (!less(r, U128{0, d})) {
            r = sub(r, U128{0, d});
            q = add(q, shl(U128{0, 1}, i));
        }
    }
    // remainder r < d: up if 2r >= d
    if (round && !less(shl(r, 1), U128{0, d})) q = add(q, U128{0, 1});
    return q;
}

// The same quotient, faster: a dividend that fits 64 bits goes to the CPU's 64-bit division
// (libgcc's on a 32-bit core), a wider one to the compiler's 128-bit division where it has one
// (64-bit CPUs), else to div_u128_shift.
[[nodiscard]] constexpr U128 div_u128(U128 n, std::uint64_t d, bool round) noexcept {
    if (n.hi == 0) {
        U128 q{0, n.lo / d};
        if (round && n.lo % d >= d - n.lo % d) q = add(q, U128{0, 1});  // 2r >= d
        return q;
    }
#if defined(__SIZEOF_INT128__)
    __extension__ using Wide = unsigned __int128;
    const Wide nn = (static_cast<Wide>(n.hi) << 64) | n.lo, q = nn / d, r = nn % d;
    U128 out{static_cast<std::uint64_t>(q >> 64), static_cast<std::uint64_t>(q)};
    if (round && static_cast<std::uint64_t>(r) >= d - static_cast<std::uint64_t>(r))
        out = add(out, U128{0, 1});
    return out;
#else
    return div_u128_shift(n, d, round);
#endif
}

// Largest magnitude a format can hold on the positive and on the negative side.
template <class Rep>
[[nodiscard]] constexpr std::uint64_t max_magnitude(bool negative) noexcept {
    if (!negative) return static_cast<std::uint64_t>(std::numeric_limits<Rep>::max());
    if constexpr (std::is_signed_v<Rep>)
        return static_cast<std::uint64_t>(std::numeric_limits<Rep>::max()) + 1u;
    else
        return 0;
}

// The raw value of sign · magnitude, clamped to Rep's range.
template <class Rep>
[[nodiscard]] constexpr Rep saturate(bool negative, U128 magnitude) noexcept {
    const std::uint64_t limit = max_magnitude<Rep>(negative);
    if (magnitude.hi != 0 || magnitude.lo >= limit)
        return negative ? std::numeric_limits<Rep>::min() : std::numeric_limits<Rep>::max();
    if (!negative) return static_cast<Rep>(magnitude.lo);
    if constexpr (std::is_signed_v<Rep>)
        return static_cast<Rep>(-static_cast<std::int64_t>(magnitude.lo));
    else
        return Rep{0};
}

template <class Rep>
[[nodiscard]] constexpr std::uint64_t magnitude(Rep r) noexcept {
    if constexpr (std::is_signed_v<Rep>)
        return r < 0 ? 0u - static_cast<std::uint64_t>(static_cast<std::int64_t>(r))
                     : static_cast<std::uint64_t>(r);
    else
        return static_cast<std::uint64_t>(r);
}
template <class Rep>
[[nodiscard]] constexpr bool negative(Rep r) noexcept {
    if constexpr (std::is_signed_v<Rep>)
        return r < 0;
    else
        return false;
}

}  // namespace fx

template <class Out, class A, class B>
constexpr Out mul(A a, B b) noexcept;
template <class Out, class A, class B>
constexpr Out div(A a, B b) noexcept;

template <class Rep, int Frac>
class Fixed {
    static_assert(std::is_integral_v<Rep> && !std::is_same_v<Rep, bool> && sizeof(Rep) <= 8,
                  "Fixed holds its value in an integer of 8 to 64 bits");
    static_assert(Frac >= 0 && Frac < static_cast<int>(8 * sizeof(Rep)),
                  "fraction bits must fit the integer");

public:
    using rep = Rep;
    static constexpr bool kSigned = std::is_signed_v<Rep>;
    static constexpr int kBits = static_cast<int>(8 * sizeof(Rep));
    static constexpr int kFrac = Frac;
    static constexpr int kInt = kBits - Frac - (kSigned ? 1 : 0);  // integer bits, sign excluded

    constexpr Fixed() noexcept = default;
    template <std::integral I>
    constexpr explicit Fixed(I v) noexcept
        : raw_(fx::saturate<Rep>(fx::negative(v), fx::shl(fx::U128{0, fx::magnitude(v)}, Frac))) {}
    template <std::floating_point F>
    constexpr explicit Fixed(F v) noexcept : raw_(from_double(static_cast<double>(v))) {}
    // Another format: rounded to this one's resolution, saturated to its range.
    template <class R2, int F2>
    constexpr explicit Fixed(Fixed<R2, F2> x) noexcept
        : raw_(fx::saturate<Rep>(fx::negative(x.raw()),
                                 fx::shift_round(fx::U128{0, fx::magnitude(x.raw())}, F2 - Frac))) {
    }

    [[nodiscard]] static constexpr Fixed from_raw(Rep r) noexcept {
        Fixed f;
        f.raw_ = r;
        return f;
    }
    [[nodiscard]] constexpr Rep raw() const noexcept { return raw_; }
    // Exact where the value has at most 53 significant bits.
    [[nodiscard]] constexpr explicit operator double() const noexcept {
        return static_cast<double>(raw_) * fx::pow2(-Frac);
    }
    [[nodiscard]] constexpr explicit operator float() const noexcept {
        return static_cast<float>(static_cast<double>(*this));
    }

    // One unit in the last place, and the ends of the range.
    [[nodiscard]] static constexpr Fixed ulp() noexcept { return from_raw(Rep{1}); }
    [[nodiscard]] static constexpr Fixed max() noexcept {
        return from_raw(std::numeric_limits<Rep>::max());
    }
    [[nodiscard]] static constexpr Fixed lowest() noexcept {
        return from_raw(std::numeric_limits<Rep>::min());
    }

    friend constexpr Fixed operator+(Fixed a, Fixed b) noexcept {
        Rep r{};
        if (!__builtin_add_overflow(a.raw_, b.raw_, &r)) return from_raw(r);
        return (kSigned && b.raw_ < Rep{0}) ? lowest() : max();
    }
    friend constexpr Fixed operator-(Fixed a, Fixed b) noexcept {
        Rep r{};
        if (!__builtin_sub_overflow(a.raw_, b.raw_, &r)) return from_raw(r);
        return (kSigned && b.raw_ < Rep{0}) ? max() : lowest();
    }
    constexpr Fixed operator-() const noexcept { return Fixed{} - *this; }
    friend constexpr Fixed operator*(Fixed a, Fixed b) noexcept { return mul<Fixed>(a, b); }
    friend constexpr Fixed operator/(Fixed a, Fixed b) noexcept { return div<Fixed>(a, b); }
    constexpr Fixed& operator+=(Fixed b) noexcept { return *this = *this + b; }
    constexpr Fixed& operator-=(Fixed b) noexcept { return *this = *this - b; }
    constexpr Fixed& operator*=(Fixed b) noexcept { return *this = *this * b; }
    constexpr Fixed& operator/=(Fixed b) noexcept { return *this = *this / b; }
    friend constexpr auto operator<=>(Fixed a, Fixed b) noexcept = default;
    friend constexpr bool operator==(Fixed a, Fixed b) noexcept = default;

private:
    static constexpr Rep from_double(double v) noexcept {
        if (v != v) return Rep{0};
        const bool neg = v < 0;
        // Scaling by a power of two is exact; the integer part too (below 2^64), and so is
        // what is left of it: one rounding, ties away from zero.
        const double scaled = (neg ? -v : v) * fx::pow2(Frac);
        const double limit = static_cast<double>(fx::max_magnitude<Rep>(neg));
        if (!(scaled < limit))
            return neg ? std::numeric_limits<Rep>::min() : std::numeric_limits<Rep>::max();
        std::uint64_t whole = static_cast<std::uint64_t>(scaled);
        if (scaled - static_cast<double>(whole) >= 0.5) ++whole;
        return fx::saturate<Rep>(neg, fx::U128{0, whole});
    }

    Rep raw_{0};
};

// a · b in the format Out, rounded once from the exact product. Also for floating point (then
// plain multiplication in Out), so that generic code can name the format of a product.
template <class Out, class A, class B>
[[nodiscard]] constexpr Out mul(A a, B b) noexcept {
    if constexpr (std::is_floating_point_v<A> && std::is_floating_point_v<B>) {
        return static_cast<Out>(a * b);
    } else {
        static_assert(is_fixed_v<A> && is_fixed_v<B> && is_fixed_v<Out>,
                      "mul: fixed by fixed, or floating by floating");
        const bool neg = fx::negative(a.raw()) != fx::negative(b.raw());
        const std::uint64_t ma = fx::magnitude(a.raw()), mb = fx::magnitude(b.raw());
        constexpr int s = A::kFrac + B::kFrac - Out::kFrac;
        using R = typename Out::rep;
        if constexpr (A::kBits + B::kBits <= 64 && s >= 1 && s <= 33) {
            // The exact product fits 64 bits, and adding half a unit cannot overflow it (two
            // 32-bit magnitudes multiply to at most 2^64 - 2^33 + 1).
            const std::uint64_t p = ma * mb;
            return Out::from_raw(
                fx::saturate<R>(neg, fx::U128{0, (p + (std::uint64_t{1} << (s - 1))) >> s}));
        } else if constexpr (A::kBits + B::kBits - s <= 64 && s <= 0) {
            // Exact: a finer result than the operands (e.g. q16_16 · uq2_14 into q31_32).
            return Out::from_raw(fx::saturate<R>(neg, fx::U128{0, (ma * mb) << -s}));
        } else {
            return Out::from_raw(fx::saturate<R>(neg, fx::shift_round(fx::mul_u64(ma, mb), s)));
        }
    }
}

// a / b in the format Out, rounded once from the exact quotient; b = 0 saturates (0 / 0 = 0).
template <class Out, class A, class B>
[[nodiscard]] constexpr Out div(A a, B b) noexcept {
    if constexpr (std::is_floating_point_v<A> && std::is_floating_point_v<B>) {
        return static_cast<Out>(a / b);
    } else {
        static_assert(is_fixed_v<A> && is_fixed_v<B> && is_fixed_v<Out>,
                      "div: fixed by fixed, or floating by floating");
        using R = typename Out::rep;
        const bool neg = fx::negative(a.raw()) != fx::negative(b.raw());
        const std::uint64_t n = fx::magnitude(a.raw()), d = fx::magnitude(b.raw());
        if (n == 0) return Out{};
        if (d == 0) return Out::from_raw(fx::saturate<R>(neg, fx::U128{1, 0}));
        // value = (n / d) · 2^(B::kFrac - A::kFrac); raw = that · 2^Out::kFrac
        const int up = Out::kFrac + B::kFrac - A::kFrac;
        fx::U128 q;
        if (up >= 0 && fx::bit_width(fx::U128{0, n}) + up <= 64) {
            const std::uint64_t nn = n << up;
            std::uint64_t qq = nn / d;
            const std::uint64_t r = nn % d;
            if (r >= d - r) ++qq;
            q = {0, qq};
        } else if (up >= 0) {
            q = fx::div_u128(fx::shl(fx::U128{0, n}, up), d, true);
        } else {
            // A coarser result than the operands: the quotient truncated to 62 more bits, then
            // rounded once (the discarded remainder cannot turn a tie into more than a tie).
            q = fx::shift_round(fx::div_u128(fx::shl(fx::U128{0, n}, 62), d, false), 62 - up);
        }
        return Out::from_raw(fx::saturate<R>(neg, q));
    }
}

// The formats (CMSIS-DSP style). "Resolution" is one unit in the last place (ulp).
//
// q15    Q1.15 in int16_t: range [-1, 1 - 2^-15], resolution 2^-15 (3.05e-5). Codes and
//        weights in [0, 1) as CMSIS-DSP's q15_t. A product of two is formed in 32 bits (Q2.30)
//        and accumulates in 64 bits (32 guard bits) before it is rounded back.
// uq2_14 UQ2.14 in uint16_t: range [0, 4 - 2^-14], resolution 2^-14 (6.10e-5). The linkage
//        as the fixed learner stores it (C^q's q-th root under the lazy scale; QHebb keeps
//        it below 4 by renormalising). Products with q16_16 are exact in 48 bits and
//        accumulate in q31_32 (64 bits: 16 guard bits over a full 48-bit product).
// q16_16 Q16.16 in int32_t: range [-32768, 32768 - 2^-16], resolution 2^-16 (1.53e-5). The
//        fixed learner's general scalar. Products are exact in 64 bits (Q32.32) and rounded
//        once.
// q31_32 Q31.32 in int64_t: range ±2^31 (±2.1e9), resolution 2^-32 (2.3e-10). Accumulator
//        for sums over all inputs (the output marginal, the Gram matrix, predictions): sums
//        of q16_16 · uq2_14 and uq2_14 · uq2_14 products are exact in it.
// uq8_56 UQ8.56 in uint64_t: range [0, 256), resolution 2^-56 (1.4e-17). The power domain of
//        the linkage: x^q of a uq2_14 value is exact in it for q = 1, 2, 4.
using q15 = Fixed<std::int16_t, 15>;
using uq2_14 = Fixed<std::uint16_t, 14>;
using q16_16 = Fixed<std::int32_t, 16>;
using q31_32 = Fixed<std::int64_t, 32>;
using uq8_56 = Fixed<std::uint64_t, 56>;

}  // namespace solar::num

namespace std {
template <class Rep, int Frac>
struct numeric_limits<solar::num::Fixed<Rep, Frac>> {
    using T = solar::num::Fixed<Rep, Frac>;
    static constexpr bool is_specialized = true;
    static constexpr bool is_signed = T::kSigned;
    static constexpr bool is_integer = false;
    static constexpr bool is_exact = true;
    static constexpr bool has_infinity = false;
    static constexpr bool has_quiet_NaN = false;
    static constexpr bool has_signaling_NaN = false;
    static constexpr bool is_bounded = true;
    static constexpr bool is_modulo = false;
    static constexpr int radix = 2;
    static constexpr int digits = T::kBits - (T::kSigned ? 1 : 0);
    static constexpr int digits10 = digits * 301 / 1000;
    static constexpr float_round_style round_style = round_to_nearest;
    // min() is the smallest positive value, as for floating point.
    static constexpr T min() noexcept { return T::ulp(); }
    static constexpr T max() noexcept { return T::max(); }
    static constexpr T lowest() noexcept { return T::lowest(); }
    static constexpr T epsilon() noexcept { return T::ulp(); }
    static constexpr T round_error() noexcept { return T::ulp(); }
    static constexpr T infinity() noexcept { return T::max(); }
    static constexpr T quiet_NaN() noexcept { return T{}; }
    static constexpr T denorm_min() noexcept { return T::ulp(); }
};
}  // namespace std
