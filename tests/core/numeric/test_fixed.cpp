// The fixed-point formats: range, resolution, rounding, saturation, and the functions' error
// bounds against double.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <tuple>

#include "solar/numeric/math.hpp"

namespace {

using namespace solar::num;

template <class T>
double d(T x) {
    return static_cast<double>(x);
}
template <class T>
double ulp() {
    return d(T::ulp());
}

TEST(Fixed, FormatsHaveTheDocumentedRangeAndResolution) {
    EXPECT_EQ(ulp<q15>(), std::ldexp(1.0, -15));
    EXPECT_EQ(d(q15::max()), 1 - std::ldexp(1.0, -15));
    EXPECT_EQ(d(q15::lowest()), -1.0);
    EXPECT_EQ(ulp<uq2_14>(), std::ldexp(1.0, -14));
    EXPECT_EQ(d(uq2_14::max()), 4 - std::ldexp(1.0, -14));
    EXPECT_EQ(d(uq2_14::lowest()), 0.0);
    EXPECT_EQ(ulp<q16_16>(), std::ldexp(1.0, -16));
    EXPECT_EQ(d(q16_16::max()), 32768 - std::ldexp(1.0, -16));
    EXPECT_EQ(d(q16_16::lowest()), -32768.0);
    EXPECT_EQ(ulp<q31_32>(), std::ldexp(1.0, -32));
    EXPECT_EQ(d(q31_32::lowest()), -std::ldexp(1.0, 31));
    EXPECT_EQ(ulp<uq8_56>(), std::ldexp(1.0, -56));
    EXPECT_NEAR(d(uq8_56::max()), 256.0, 1e-12);
    EXPECT_EQ(sizeof(uq2_14), 2u);
    EXPECT_EQ(sizeof(q16_16), 4u);
    EXPECT_EQ(std::numeric_limits<q16_16>::epsilon(), q16_16::ulp());
    EXPECT_EQ(std::numeric_limits<q16_16>::min(), q16_16::ulp());
}

TEST(Fixed, SaturatesAtTheTopAndBottomOfEachFormat) {
    EXPECT_EQ(q16_16::max() + q16_16::ulp(), q16_16::max());
    EXPECT_EQ(q16_16::lowest() - q16_16::ulp(), q16_16::lowest());
    EXPECT_EQ(-q16_16::lowest(), q16_16::max());
    EXPECT_EQ(q16_16{40000.0}, q16_16::max());
    EXPECT_EQ(q16_16{-40000}, q16_16::lowest());
    EXPECT_EQ(q16_16{200} * q16_16{200}, q16_16::max());
    EXPECT_EQ(q16_16{-200} * q16_16{200}, q16_16::lowest());
    EXPECT_EQ(q16_16{1} / q16_16{}, q16_16::max());
    EXPECT_EQ(q16_16{-1} / q16_16{}, q16_16::lowest());
    EXPECT_EQ(q16_16{} / q16_16{}, q16_16{});
    EXPECT_EQ(q16_16{30000} / q16_16{0.5}, q16_16::max());
    EXPECT_EQ(uq2_14{-1.0}, uq2_14{});
    EXPECT_EQ(uq2_14{1} - uq2_14{2}, uq2_14{});
    EXPECT_EQ(uq2_14{3} + uq2_14{3}, uq2_14::max());
    EXPECT_EQ(uq2_14{q16_16{5}}, uq2_14::max());
    EXPECT_EQ(q15{1.0}, q15::max());
    EXPECT_EQ(q15{0.5} * q15{-1.0}, q15{-0.5});
    EXPECT_EQ(q31_32::max() + q31_32::ulp(), q31_32::max());
    EXPECT_EQ(uq8_56::max() + uq8_56::ulp(), uq8_56::max());
    EXPECT_EQ(q16_16{std::numeric_limits<double>::infinity()}, q16_16::max());
    EXPECT_EQ(q16_16{std::nan("")}, q16_16{});
}

TEST(Fixed, RoundsToNearestWithTiesAwayFromZero) {
    const double u = ulp<q16_16>();
    EXPECT_EQ(q16_16{0.5 * u}, q16_16::ulp());  // the smallest positive value: a tie rounds up
    EXPECT_EQ(q16_16{0.49 * u}, q16_16{});
    EXPECT_EQ(q16_16{-0.5 * u}, -q16_16::ulp());
    EXPECT_EQ(q16_16{1.5 * u}, q16_16::from_raw(2));
    EXPECT_EQ(q16_16{-1.5 * u}, q16_16::from_raw(-2));
    const q16_16 half{0.5};
    EXPECT_EQ(q16_16::ulp() * half, q16_16::ulp());  // exactly half a unit
    EXPECT_EQ(q16_16::ulp() * q16_16{0.4}, q16_16{});
    EXPECT_EQ(-q16_16::ulp() * half, -q16_16::ulp());
    EXPECT_EQ(q16_16::from_raw(1) / q16_16{3}, q16_16{});
    EXPECT_EQ(q16_16::from_raw(2) / q16_16{3}, q16_16::ulp());
    EXPECT_EQ(round_to_int(q16_16{2.5}), 3);
    EXPECT_EQ(round_to_int(q16_16{-2.5}), -3);
    EXPECT_EQ(round_to_int(q16_16{-2.49}), -2);
    EXPECT_EQ(d(floor(q16_16{-2.25})), -3.0);
    EXPECT_EQ(d(floor(q16_16{2.75})), 2.0);
    EXPECT_EQ(d(wrap(q16_16{-1}, q16_16{15})), 14.0);
    EXPECT_EQ(d(wrap(q16_16{31.5}, q16_16{15})), 1.5);
}

// Every arithmetic result is the exactly rounded value of the exact one (within the range).
template <class T>
void expect_exactly_rounded(double lo, double hi, std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> dist(lo, hi);
    const double u = ulp<T>();
    double worst = 0;
    for (int i = 0; i < 20000; ++i) {
        const T a{dist(rng)}, b{dist(rng)};
        const double x = d(a), y = d(b);
        const double sums[] = {x + y, x - y, x * y};
        const T got[] = {a + b, a - b, a * b};
        for (int k = 0; k < 3; ++k) {
            if (sums[k] > d(T::max()) || sums[k] < d(T::lowest())) continue;
            worst = std::max(worst, std::abs(d(got[k]) - sums[k]) / u);
        }
        if (y != 0 && std::abs(x / y) < d(T::max()))
            worst = std::max(worst, std::abs(d(a / b) - x / y) / u);
    }
    EXPECT_LE(worst, 0.5 + 1e-9);
}

TEST(Fixed, ArithmeticIsExactlyRoundedOnRandomInputs) {
    expect_exactly_rounded<q16_16>(-180, 180, 1);
    expect_exactly_rounded<q16_16>(-1, 1, 2);
    expect_exactly_rounded<q15>(-1, 1, 3);
    expect_exactly_rounded<uq2_14>(0, 2, 4);
}

__extension__ using u128 = unsigned __int128;  // the compiler's, on 64-bit hosts: the reference

TEST(Fixed, WideProductsAndQuotientsMatchA128BitReference) {
    std::mt19937_64 rng(5);
    for (int i = 0; i < 20000; ++i) {
        const std::uint64_t a = rng(), b = rng();
        const fx::U128 p = fx::mul_u64(a, b);
        const u128 ref = static_cast<u128>(a) * b;
        ASSERT_EQ(p.hi, static_cast<std::uint64_t>(ref >> 64));
        ASSERT_EQ(p.lo, static_cast<std::uint64_t>(ref));
        // Quotients of the wide product and of a 64-bit dividend, truncated and rounded, by
        // the dispatching division and by the shift-and-subtract one a 32-bit core runs.
        const std::uint64_t dv = std::max<std::uint64_t>(1, rng() >> (rng() % 63));
        for (const fx::U128 n : {p, fx::U128{0, p.lo >> (rng() % 64)}})
            for (const bool round : {false, true}) {
                const u128 nn = (static_cast<u128>(n.hi) << 64) | n.lo;
                const u128 qr = nn / dv + (round && 2 * (nn % dv) >= dv ? 1 : 0);
                for (const fx::U128 q :
                     {fx::div_u128(n, dv, round), fx::div_u128_shift(n, dv, round)}) {
                    ASSERT_EQ(q.hi, static_cast<std::uint64_t>(qr >> 64));
                    ASSERT_EQ(q.lo, static_cast<std::uint64_t>(qr));
                }
            }
    }
    // Ties round away (up, for magnitudes), in both divisions and on both sides of 64 bits.
    for (const auto& [n, d, down] :
         {std::tuple{fx::U128{0, 3}, std::uint64_t{2}, std::uint64_t{1}},
          std::tuple{fx::U128{0, 5}, std::uint64_t{10}, std::uint64_t{0}},
          std::tuple{fx::U128{1, 1}, std::uint64_t{2}, std::uint64_t{1} << 63}}) {
        // n / d = down + 1/2 exactly: truncated it is down, rounded down + 1.
        for (const fx::U128 q : {fx::div_u128(n, d, false), fx::div_u128_shift(n, d, false)})
            EXPECT_TRUE(q.hi == 0 && q.lo == down);
        for (const fx::U128 q : {fx::div_u128(n, d, true), fx::div_u128_shift(n, d, true)})
            EXPECT_TRUE(q.hi == 0 && q.lo == down + 1);
    }
    // Mixed formats: q16_16 · uq2_14 is exact in q31_32; q31_32 / q16_16 rounds once.
    const q16_16 a{-3.14159};
    const uq2_14 b{1.23456};
    EXPECT_EQ(d(mul<q31_32>(a, b)), d(a) * d(b));
    const q31_32 big{123456.789};
    EXPECT_NEAR(d(div<q16_16>(big, q16_16{7})), 123456.789 / 7, 0.5 * ulp<q16_16>() + 1e-9);
    EXPECT_NEAR(d(div<q16_16>(uq8_56{0.75}, q16_16{3})), 0.25, 1e-12);
}

// The corners a review found: a double converted with one rounding where 2^52 <= |x| 2^F < 2^53
// (adding 0.5 first rounded twice), atan2 of wide formats, round_to_int beyond int.
TEST(Fixed, EdgeCasesRoundOnceAndClamp) {
    const double x = (std::ldexp(1.0, 52) + 1) * std::ldexp(1.0, -56);  // in [1/16, 1/8)
    EXPECT_EQ(uq8_56{x}.raw(), (std::uint64_t{1} << 52) + 1);
    EXPECT_EQ(q16_16{0.49999999999999994 * ulp<q16_16>()}, q16_16{});
    EXPECT_NEAR(d(atan2(q31_32{1 - std::ldexp(1.0, -32)}, q31_32{2})), std::atan2(1.0, 2.0), 2e-6);
    EXPECT_NEAR(d(atan2(q31_32{-3e8}, q31_32{1e9})), std::atan2(-3e8, 1e9), 2e-6);
    EXPECT_EQ(round_to_int(q31_32::max()), 2147483647);
    EXPECT_EQ(round_to_int(q31_32::lowest()), -2147483647 - 1);
    EXPECT_EQ(d(div<q16_16>(q16_16{}, q16_16{3})), 0.0);
}

TEST(Fixed, ConvertsBetweenFormatsRounded) {
    EXPECT_EQ(d(q16_16{uq2_14{1.5}}), 1.5);
    EXPECT_EQ(d(uq2_14{q16_16::from_raw(3)}), ulp<uq2_14>());  // 0.75 ulp of uq2_14 rounds up
    EXPECT_EQ(d(uq2_14{q16_16::from_raw(1)}), 0.0);
    EXPECT_EQ(d(q31_32{q16_16{-2.75}}), -2.75);
    EXPECT_EQ(d(q16_16{q31_32{-1e6}}), -32768.0);
}

// The functions' stated error bounds (fixed_math.hpp), measured against libm in double.
template <class F, class G>
double worst_error(double lo, double hi, int n, F fixed_fn, G ref) {
    double worst = 0;
    for (int i = 0; i <= n; ++i) {
        const double x = lo + (hi - lo) * i / n;
        const q16_16 fx{x};
        worst = std::max(worst, std::abs(d(fixed_fn(fx)) - ref(d(fx))));
    }
    return worst;
}

TEST(FixedMath, SqrtIsWithinHalfAUnit) {
    const double u = ulp<q16_16>();
    EXPECT_LE(
        worst_error(
            0, 4, 100000, [](q16_16 x) { return sqrt(x); }, [](double x) { return std::sqrt(x); }),
        0.5 * u + 1e-12);
    EXPECT_LE(worst_error(
                  4, 32000, 100000, [](q16_16 x) { return sqrt(x); },
                  [](double x) { return std::sqrt(x); }),
              0.5 * u + 1e-12);
    EXPECT_EQ(sqrt(q16_16{-1}), q16_16{});
    EXPECT_NEAR(d(sqrt(q31_32{1e9})), std::sqrt(1e9), 0.5 * ulp<q31_32>() + 1e-9);
    EXPECT_NEAR(d(sqrt(uq2_14{2})), std::sqrt(2.0), 0.5 * ulp<uq2_14>());
}

TEST(FixedMath, TrigonometryIsWithinItsTableBound) {
    const double u = ulp<q16_16>();
    EXPECT_LE(
        worst_error(
            -20, 20, 200000, [](q16_16 x) { return sin(x); }, [](double x) { return std::sin(x); }),
        4.8e-6 + 0.5 * u);
    EXPECT_LE(
        worst_error(
            -20, 20, 200000, [](q16_16 x) { return cos(x); }, [](double x) { return std::cos(x); }),
        4.8e-6 + 0.5 * u);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> dist(-1000, 1000);
    double worst = 0;
    for (int i = 0; i < 100000; ++i) {
        const q16_16 y{dist(rng) / (i % 3 == 0 ? 1000 : 1)}, x{dist(rng)};
        worst = std::max(worst, std::abs(d(atan2(y, x)) - std::atan2(d(y), d(x))));
    }
    EXPECT_LE(worst, 1.3e-6 + 0.5 * u);
    EXPECT_EQ(atan2(q16_16{}, q16_16{}), q16_16{});
    EXPECT_NEAR(d(atan2(q16_16{}, q16_16{-1})), std::numbers::pi, 0.5 * u);
    EXPECT_NEAR(d(atan2(q16_16{1}, q16_16{})), std::numbers::pi / 2, 0.5 * u);
}

TEST(FixedMath, LogExpAndPowAreWithinTheirBounds) {
    const double u = ulp<q16_16>();
    EXPECT_LE(
        worst_error(
            u, 4, 100000, [](q16_16 x) { return log(x); }, [](double x) { return std::log(x); }),
        2e-6 + 0.5 * u);
    EXPECT_LE(worst_error(
                  4, 32767, 100000, [](q16_16 x) { return log(x); },
                  [](double x) { return std::log(x); }),
              2e-6 + 0.5 * u);
    EXPECT_EQ(log(q16_16{}), q16_16::lowest());
    double worst_rel = 0;
    for (int i = 0; i <= 100000; ++i) {
        const q16_16 x{-11 + 21.0 * i / 100000};
        const double ref = std::exp(d(x));
        worst_rel = std::max(worst_rel, std::abs(d(exp(x)) - ref) / (ref + u / 1e-6));
    }
    EXPECT_LE(worst_rel, 1e-6 + 0.5e-6);
    EXPECT_EQ(exp(q16_16{11}), q16_16::max());
    EXPECT_EQ(exp(q16_16{-30}), q16_16{});
    // pow(κ, 4) as the coherence weighting takes it: against double, within the bounds above.
    for (double x = 0.01; x <= 1; x += 0.01)
        EXPECT_NEAR(d(pow(q16_16{x}, q16_16{4})), std::pow(d(q16_16{x}), 4.0), 1e-5) << x;
    EXPECT_EQ(pow(q16_16{}, q16_16{2}), q16_16{});
    EXPECT_EQ(pow(q16_16{3}, q16_16{}), q16_16{1});
}

TEST(FixedMath, TheTablesMeetTheirInterpolationBounds) {
    // Between the entries, each table read with lerp against the function it samples.
    double ws = 0, wa = 0, wl = 0, we = 0;
    for (std::uint64_t p = 0; p <= (std::uint64_t{1} << 32); p += 4093) {
        const double x = static_cast<double>(p) / 4294967296.0;
        ws = std::max(ws, std::abs(static_cast<double>(fx::lerp(fx::kSin, p)) / 2147483648.0 -
                                   std::sin(x * std::numbers::pi / 2)));
        wa = std::max(wa, std::abs(static_cast<double>(fx::lerp(fx::kAtan, p)) / 4294967296.0 -
                                   std::atan(x)));
        wl = std::max(wl, std::abs(static_cast<double>(fx::lerp(fx::kLog2, p)) / 2147483648.0 -
                                   std::log2(1 + x)));
        we = std::max(we, std::abs(static_cast<double>(fx::lerp(fx::kExp2, p)) / 1073741824.0 -
                                   std::exp2(x)));
    }
    EXPECT_LE(ws, 4.8e-6);
    EXPECT_LE(wa, 1.3e-6);
    EXPECT_LE(wl, 2.8e-6);
    EXPECT_LE(we, 1.9e-6);
    EXPECT_GT(ws, 1e-7);  // the bound is of the interpolation, not of a wrong table
}

}  // namespace
