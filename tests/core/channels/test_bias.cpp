// Decoding bias: none for cos² local decoding; B-spline naive vs prefiltered; prefilter itself.
#include <cmath>

#include "test_helpers.hpp"

namespace solar::channels::test {
namespace {

template <class BasisT>
double worst_bias(Readout r, int steps = 4000) {
    const Encoder<BasisT, LinearLayout<double, 15>> enc({-1.0, 1.0});
    double worst = 0;
    sweep(-1.0, 1.0, steps, [&](double x) {
        const double b = bias_in_spacings(r, enc, x);
        EXPECT_FALSE(std::isnan(b)) << to_string(r) << " decoded nothing at " << x;
        worst = std::max(worst, std::abs(b));
    });
    return worst;
}

TEST(Bias, Cos2LocalDecodingIsUnbiased) {
    EXPECT_LE(worst_bias<Cos2Basis>(Readout::kLocal), 1e-6);
    EXPECT_LE(worst_bias<Cos2Basis>(Readout::kMaximumLikelihood), 1e-6);
}

TEST(Bias, PopulationVectorOnCos2IsBiased) {
    // Centre of mass of cos² channels: (1/√3) sin(2πd/3) instead of d, ~0.04 spacings.
    const double b = worst_bias<Cos2Basis>(Readout::kPopulation);
    EXPECT_GT(b, 0.03);
    EXPECT_LT(b, 0.06);
}

TEST(Bias, NaiveBSplineReadoutIsBiasedAndThePrefilteredOneIsExact) {
    const double naive = worst_bias<BSpline2Basis>(Readout::kBSplinePeak);
    const double prefiltered = worst_bias<BSpline2Basis>(Readout::kBSplinePrefilterMoment);
    EXPECT_GT(naive, 0.1);  // pulled towards channel centres by ~0.15 spacings (README 0.15)
    EXPECT_LT(naive, 0.2);
    EXPECT_LE(prefiltered, 1e-12);  // README: 1.4e-15, rounding only
}

TEST(Bias, GaussianLocalDecodingIsBiasedByAboutTwoHundredthsOfASpacing) {
    const double b = worst_bias<GaussianBasis>(Readout::kLocal);
    EXPECT_GT(b, 0.015);  // README: 2.1e-2
    EXPECT_LT(b, 0.025);
}

TEST(Prefilter, UndoesTheSampledBSplineSmoothing) {
    // s = (1/8, 6/8, 1/8) * a for coefficients a that vanish near the ends; the prefilter
    // must give a back, on a linear and on a cyclic vector.
    constexpr int n = 16;
    Dense<double, n> a = Dense<double, n>::Zero();
    for (int k = 2; k < n - 2; ++k) a(k) = std::sin(0.7 * k) + 0.3 * (k % 3);
    Dense<double, n> s = Dense<double, n>::Zero();
    for (int k = 0; k < n; ++k) {
        const double left = k > 0 ? a(k - 1) : 0.0, right = k + 1 < n ? a(k + 1) : 0.0;
        s(k) = (left + 6.0 * a(k) + right) / 8.0;
    }
    EXPECT_LE((bspline_prefilter<false, double, n>(s) - a).cwiseAbs().maxCoeff(), 1e-12);

    Dense<double, n> ac;
    for (int k = 0; k < n; ++k) ac(k) = std::cos(0.9 * k) + 2.0;
    Dense<double, n> sc;
    for (int k = 0; k < n; ++k) sc(k) = (ac((k + n - 1) % n) + 6.0 * ac(k) + ac((k + 1) % n)) / 8.0;
    EXPECT_LE((bspline_prefilter<true, double, n>(sc) - ac).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Prefilter, SeparatesTwoBSplineValuesAndKeepsTheirMass) {
    const LinearLayout<double, 21> layout{0.0, 19.0};
    const Encoder<BSpline2Basis, LinearLayout<double, 21>> enc(layout);
    const Dense<double, 21> c = 0.6 * enc.encode_dense(5.2) + 0.4 * enc.encode_dense(11.7);
    const auto m = decode_bspline<3>(layout, c);
    ASSERT_EQ(m.count, 2);
    EXPECT_NEAR(m[0].value, 5.2, 1e-12);
    EXPECT_NEAR(m[1].value, 11.7, 1e-12);
    EXPECT_NEAR(m[0].evidence, 0.6, 1e-12);
    EXPECT_NEAR(m[1].evidence, 0.4, 1e-12);
}

}  // namespace
}  // namespace solar::channels::test
