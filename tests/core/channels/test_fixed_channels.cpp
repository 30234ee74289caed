// Channel coding in Q16.16 against the double reference: the same templates, within stated
// bounds (the cos and atan tables of fixed_math.hpp, and 2^-16 in positions and values).
#include <cmath>
#include <random>

#include "test_helpers.hpp"

namespace solar::channels::test {
namespace {

using Q = num::q16_16;
constexpr double kUlp = 1.0 / 65536;

template <int N>
struct Pair {
    LinearLayout<Q, N> fixed_layout;
    LinearLayout<double, N> ref_layout;
    Encoder<Cos2Basis, LinearLayout<Q, N>> fixed{fixed_layout};
    Encoder<Cos2Basis, LinearLayout<double, N>> ref{ref_layout};
    Pair(double lo, double hi) : fixed_layout{Q{lo}, Q{hi}}, ref_layout{lo, hi} {}
};

// Bound on a weight: the position (2 ulp), π/3 (½ ulp · d), cos (4.8e-6 + ½ ulp), the square
// (2 · that + ½ ulp): below 5 ulp.
constexpr double kWeightTol = 5 * kUlp;

TEST(FixedChannels, Cos2WeightsMatchDoubleOnRandomValues) {
    Pair<15> p(-1, 1);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> dist(-1.2, 1.2);
    double worst = 0, worst_sum = 0;
    for (int i = 0; i < 50000; ++i) {
        const Q x{dist(rng)};
        const auto cf = p.fixed.encode(x);
        const auto cd = p.ref.encode(static_cast<double>(x));
        ASSERT_EQ(cf.status, cd.status);
        ASSERT_EQ(cf.first, cd.first) << static_cast<double>(x);
        double sum = 0;
        for (std::size_t k = 0; k < 3; ++k) {
            worst = std::max(worst, std::abs(static_cast<double>(cf.weight[k]) - cd.weight[k]));
            sum += static_cast<double>(cf.weight[k]);
        }
        worst_sum = std::max(worst_sum, std::abs(sum - 1.5));
    }
    EXPECT_LE(worst, kWeightTol);
    EXPECT_LE(worst_sum, 3 * kWeightTol);
    EXPECT_GT(worst, 0.0);  // it is fixed point: not bit-equal to double
}

// One encoded value decodes back to itself: within 2e-4 spacings (the atan table, the
// weights' 5 ulp, and the position's and value's rounding).
TEST(FixedChannels, LocalDecodingRoundTripsWithinTheBound) {
    Pair<15> p(-1, 1);
    const double spacing = 2.0 / 13;
    double worst = 0;
    for (int i = 0; i <= 20000; ++i) {
        const Q x{-1 + 2.0 * i / 20000};
        const auto m = decode_local<1>(p.fixed_layout, p.fixed.encode_dense(x));
        ASSERT_EQ(m.count, 1) << static_cast<double>(x);
        worst = std::max(worst, std::abs(static_cast<double>(m[0].value) - static_cast<double>(x)));
        EXPECT_NEAR(static_cast<double>(m[0].coherence), 1.0, 1e-3);
        EXPECT_NEAR(static_cast<double>(m[0].evidence), 1.0, 1e-4);
    }
    EXPECT_LE(worst / spacing, 2e-4);
}

// Two values far apart stay two modes, each decoded where double decodes it, strongest first.
TEST(FixedChannels, TwoModesDecodeLikeDouble) {
    Pair<15> p(-1, 1);
    std::mt19937 rng(12);
    std::uniform_real_distribution<double> dist(-1, 1);
    int compared = 0;
    for (int i = 0; i < 5000; ++i) {
        const double a = dist(rng), b = dist(rng), wa = 0.3 + 0.7 * (i % 7) / 7.0;
        if (std::abs(a - b) < 0.5) continue;
        Dense<Q, 15> cf = p.fixed.encode_dense(Q{a}) * Q{wa} + p.fixed.encode_dense(Q{b});
        Dense<double, 15> cd =
            p.ref.encode_dense(static_cast<double>(Q{a})) * static_cast<double>(Q{wa}) +
            p.ref.encode_dense(static_cast<double>(Q{b}));
        const auto mf = decode_local<2>(p.fixed_layout, cf);
        const auto md = decode_local<2>(p.ref_layout, cd);
        ASSERT_EQ(mf.count, md.count);
        for (int k = 0; k < md.count; ++k) {
            if (std::abs(md[0].evidence - md[1].evidence) < 1e-3) continue;  // order is a tie
            EXPECT_NEAR(static_cast<double>(mf[k].value), md[k].value, 3e-4) << a << " " << b;
            EXPECT_NEAR(static_cast<double>(mf[k].evidence), md[k].evidence, 1e-4);
        }
        ++compared;
    }
    EXPECT_GT(compared, 2000);
}

// The spacing 2π/12 is itself rounded to 2^-16 (relative 1.5e-5), so the position drifts by up
// to 1.5e-5 of itself: over two periods (t < 24) a weight is within 5 ulp + 4e-4.
TEST(FixedChannels, ModularCodesWrapAcrossThePeriod) {
    const ModularLayout<Q, 12> lf{Q{}, Q{2 * std::numbers::pi}};
    const ModularLayout<double, 12> ld{0, static_cast<double>(Q{2 * std::numbers::pi})};
    const Encoder<Cos2Basis, ModularLayout<Q, 12>> ef{lf};
    const Encoder<Cos2Basis, ModularLayout<double, 12>> ed{ld};
    for (double x = -7; x <= 7; x += 0.01) {
        const Q xf{x};
        const auto cf = ef.encode(xf);
        const auto cd = ed.encode(static_cast<double>(xf));
        ASSERT_EQ(cf.first, cd.first) << x;
        for (std::size_t k = 0; k < 3; ++k)
            EXPECT_NEAR(static_cast<double>(cf.weight[k]), cd.weight[k], kWeightTol + 4e-4) << x;
        const auto m = decode_local<1>(lf, ef.encode_dense(xf));
        ASSERT_EQ(m.count, 1);
        const double back = static_cast<double>(m[0].value);
        const double want = std::fmod(
            std::fmod(static_cast<double>(xf), 2 * std::numbers::pi) + 2 * std::numbers::pi,
            2 * std::numbers::pi);
        const double diff = std::remainder(back - want, 2 * std::numbers::pi);
        EXPECT_LE(std::abs(diff), 1e-3) << x;
    }
}

// What a fixed format makes of bad input: it has no NaN (a NaN converted to it is 0, an
// infinity the end of the range), so a code is never empty for lack of a finite value;
// out-of-range values clamp or are refused as in floating point, and a broken layout encodes
// nothing.
TEST(FixedChannels, OutOfRangeAndBrokenLayoutsBehaveAsInFloatingPoint) {
    Pair<7> p(0, 1);
    EXPECT_EQ(p.fixed.encode(Q{1.5}).status, Input::kAboveRange);
    EXPECT_EQ(p.fixed.encode(Q{-0.5}).status, Input::kBelowRange);
    EXPECT_FALSE(p.fixed.encode(Q{1.5}).empty());
    const Encoder<Cos2Basis, LinearLayout<Q, 7>> reject{p.fixed_layout, {}, OutOfRange::kReject};
    EXPECT_TRUE(reject.encode(Q{1.5}).empty());
    const LinearLayout<Q, 7> broken{Q{1}, Q{1}};
    const Encoder<Cos2Basis, LinearLayout<Q, 7>> eb{broken};
    EXPECT_EQ(eb.encode(Q{0.5}).status, Input::kBadLayout);
    EXPECT_TRUE(eb.encode(Q{0.5}).empty());
    EXPECT_EQ(Q{std::nan("")}, Q{});
    const auto zero = decode_local<2>(p.fixed_layout, Dense<Q, 7>::Zero().eval());
    EXPECT_EQ(zero.count, 0);
    EXPECT_EQ(zero.status, Decode::kNoMode);
}

}  // namespace
}  // namespace solar::channels::test
