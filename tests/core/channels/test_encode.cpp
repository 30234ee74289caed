// Encoding: the cos² invariants (3 channels, sum 3/2, squares 9/8) and layout mappings.
#include <cmath>

#include "test_helpers.hpp"

namespace solar::channels::test {
namespace {

template <class C>
class EncodeTest : public ::testing::Test {};
TYPED_TEST_SUITE(EncodeTest, Configs);

TYPED_TEST(EncodeTest, Cos2SumAndSumOfSquaresAreConstantOverTheWholeRange) {
    using S = typename TypeParam::Scalar;
    const typename TypeParam::Cos2 enc({S(-1), S(1)});
    sweep<S>(S(-1), S(1), 4000, [&](S x) {
        const auto code = enc.encode(x);
        ASSERT_EQ(code.status, Input::kOk) << x;
        double sum = 0, sq = 0;
        for (const S w : code.weight) {
            sum += static_cast<double>(w);
            sq += static_cast<double>(w) * static_cast<double>(w);
        }
        EXPECT_NEAR(sum, 1.5, TypeParam::kSumTol) << "x=" << x;
        EXPECT_NEAR(sq, 9.0 / 8.0, TypeParam::kSumTol) << "x=" << x;
    });
}

TYPED_TEST(EncodeTest, ExactlyThreeAdjacentChannelsAreActive) {
    using S = typename TypeParam::Scalar;
    constexpr int n = TypeParam::kN;
    const typename TypeParam::Cos2 enc({S(0.2), S(3.7)});
    sweep<S>(S(0.2), S(3.7), 3000, [&](S x) {
        const auto code = enc.encode(x);
        const auto dense = to_dense(code);
        int nonzero = 0, outside = 0;
        for (int k = 0; k < n; ++k) {
            const bool in_code = k >= code.first && k < code.first + 3;
            if (dense(k) != S(0)) (in_code ? nonzero : outside)++;
        }
        EXPECT_EQ(outside, 0) << "x=" << x;
        // A position exactly half-way between centres gives the third channel cos²(π/2) = 0.
        const double t = static_cast<double>(enc.layout().position(x).t);
        const bool half = std::abs(t - std::floor(t) - 0.5) < 1e-4;
        if (!half) {
            EXPECT_EQ(nonzero, 3) << "x=" << x;
        }
        EXPECT_GE(nonzero, 2);
    });
}

TYPED_TEST(EncodeTest, LinearLayoutPlacesTheEndsHalfASpacingInside) {
    using S = typename TypeParam::Scalar;
    constexpr int n = TypeParam::kN;
    const typename TypeParam::Linear layout{S(-2), S(6)};
    EXPECT_NEAR(static_cast<double>(layout.position(S(-2)).t), 0.5, 1e-6);
    EXPECT_NEAR(static_cast<double>(layout.position(S(6)).t), n - 1.5, 1e-5);
    EXPECT_NEAR(static_cast<double>(layout.value(S(0.5))), -2.0, 1e-5);
    EXPECT_NEAR(static_cast<double>(layout.value(S(n - 1.5))), 6.0, 1e-5);
    EXPECT_NEAR(static_cast<double>(layout.spacing()), 8.0 / (n - 2), 1e-6);
    // Both ends still get three channels, the first and last sitting outside the range.
    const typename TypeParam::Cos2 enc(layout);
    EXPECT_EQ(enc.encode(S(-2)).first, 0);
    EXPECT_EQ(enc.encode(S(6)).first, n - 3);
}

TYPED_TEST(EncodeTest, ModularLayoutWrapsCodesAcrossThePeriod) {
    using S = typename TypeParam::Scalar;
    constexpr int n = TypeParam::kN;
    const S pi = num::kPi<S>;
    const typename TypeParam::Cos2Modular enc({-pi, S(2) * pi});
    const auto at_lo = enc.encode(-pi);
    EXPECT_EQ(at_lo.first, n - 1);  // channels n-1, 0, 1
    EXPECT_EQ(at_lo.index(1), 0);
    EXPECT_EQ(at_lo.index(2), 1);
    // One period later is the same code.
    const auto again = enc.encode(S(3) * pi - S(0.1));
    const auto before = enc.encode(-pi - S(0.1));
    EXPECT_EQ(again.first, before.first);
    for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(static_cast<double>(again.weight[static_cast<std::size_t>(k)]),
                    static_cast<double>(before.weight[static_cast<std::size_t>(k)]), 1e-5);
    double sum = 0;
    for (const S w : again.weight) sum += static_cast<double>(w);
    EXPECT_NEAR(sum, 1.5, TypeParam::kSumTol);
}

TEST(EncodeLog, LogLayoutIsFineNearLoAndCoarseNearHi) {
    const LogLayout<double, 15> layout{1.0, 100.0, 0.0};
    ASSERT_TRUE(layout.valid());
    EXPECT_NEAR(layout.position(1.0).t, 0.5, 1e-12);
    EXPECT_NEAR(layout.position(100.0).t, 13.5, 1e-12);
    EXPECT_NEAR(layout.position(10.0).t, 7.0, 1e-12);  // the geometric middle
    EXPECT_NEAR(layout.spacing_at(100.0) / layout.spacing_at(1.0), 100.0, 1e-9);
    const Encoder<Cos2Basis, LogLayout<double, 15>> enc(layout);
    for (const double x : {1.0, 1.7, 10.0, 42.0, 100.0}) {
        const auto m = decode_local<1>(layout, enc.encode_dense(x));
        ASSERT_EQ(m.count, 1);
        EXPECT_NEAR(m.strongest().value, x, 1e-12 * layout.spacing_at(x)) << x;
    }
}

TEST(EncodeBases, BSplineSumsToOneAndGaussianLooksLikeCos2) {
    const Encoder<BSpline2Basis, LinearLayout<double, 15>> bs({0.0, 1.0});
    double sq_min = 1e9, sq_max = 0;
    sweep(0.0, 1.0, 1000, [&](double x) {
        const auto b = bs.encode(x);
        EXPECT_NEAR(b.weight[0] + b.weight[1] + b.weight[2], 1.0, 1e-14);
        const double sq =
            b.weight[0] * b.weight[0] + b.weight[1] * b.weight[1] + b.weight[2] * b.weight[2];
        sq_min = std::min(sq_min, sq);
        sq_max = std::max(sq_max, sq);
    });
    // The Gaussian is cos²'s look-alike: equal at a centre, within 2 % half a spacing out.
    const GaussianBasis g;
    const Cos2Basis c;
    EXPECT_DOUBLE_EQ(g(0.0), c(0.0));
    EXPECT_NEAR(g(0.5) / c(0.5), 1.0, 0.02);
    EXPECT_EQ(g(1.5), 0.0);  // truncated to the 3 nearest channels
    // The B-spline's L2 norm depends on the value: this is where its decoding bias comes from.
    EXPECT_GT(sq_max - sq_min, 0.09);  // 0.59375 at a centre, 0.5 half-way
}

// What an encoder takes from cos² at once (a cosine and a sine instead of three cosines) is the
// three values, to within `tol` absolute (the outer ones cancel near |d| = 1/2), summing to the
// code's mass 3/2.
template <class S>
void cos2_triple_is_the_three_values(double tol) {
    const Cos2Basis c;
    sweep<S>(S(-0.5), S(0.5), 2001, [&](S d) {
        const std::array<S, 3> t = c.triple(d);
        const std::array<S, 3> each = {c(d + S(1)), c(d), c(d - S(1))};
        double sum = 0;
        for (std::size_t i = 0; i < 3; ++i) {
            EXPECT_NEAR(static_cast<double>(t[i]), static_cast<double>(each[i]), tol)
                << "d=" << d << " channel " << i;
            sum += static_cast<double>(t[i]);
        }
        EXPECT_NEAR(sum, 1.5, 3 * tol) << "d=" << d;
    });
}
TEST(EncodeBases, Cos2TripleIsTheThreeValuesAtOnce) {
    cos2_triple_is_the_three_values<float>(3e-7);
    cos2_triple_is_the_three_values<double>(1e-15);
}

}  // namespace
}  // namespace solar::channels::test
