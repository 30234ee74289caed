// LocalRegression: each channel's RLS equals closed-form weighted least squares; a channel that
// knows little defers to the association's own value; drift follows a change without wind-up.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>
#include <solar/learn/learn.hpp>
#include <vector>

namespace solar::learn::test {
namespace {

namespace ch = solar::channels;
constexpr int kK = 9, kP = 4;
using Reg = LocalRegression<kK, kP, double>;
const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<double, kK>> kOut({-1.0, 1.0});

std::unique_ptr<Reg> regression(double drift, double prior_variance) {
    return std::make_unique<Reg>(Reg::Params{drift, prior_variance});
}

TEST(LocalRegression, EachChannelIsWeightedLeastSquares) {
    const double prior = 4;
    auto reg = regression(0.0, prior);
    std::mt19937_64 rng(11);
    std::normal_distribution<double> g(0.0, 1.0);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    struct Sample {
        Eigen::Vector4d z;
        double y, a;
    };
    std::vector<std::vector<Sample>> seen(kK);
    for (int n = 0; n < 400; ++n) {
        const Eigen::Vector4d z(1.0, g(rng), g(rng), g(rng));
        const double y = unit(rng);
        const auto u = output_from<double, kK>(kOut.encode(y));
        // The target depends on the features, plus noise, so the fit is not exact.
        const double target = 0.3 * z(1) - 0.2 * z(2) + 0.1 * y + 0.05 * g(rng);
        ASSERT_TRUE(reg->train(z, target, u));
        for (int o = 0; o < u.count; ++o)
            seen[static_cast<std::size_t>(u.index[static_cast<std::size_t>(o)])].push_back(
                {z, target, u.value[static_cast<std::size_t>(o)] / 1.5});
    }
    const Eigen::Vector4d probe(1.0, 0.5, -0.3, 0.8);
    for (int k = 0; k < kK; ++k) {
        const auto& s = seen[static_cast<std::size_t>(k)];
        // Only samples with a weight above 1e-6 train a channel (as the learner does).
        Eigen::Matrix4d a = Eigen::Matrix4d::Zero();
        Eigen::Vector4d b = Eigen::Vector4d::Zero();
        double weight = 0;
        for (auto it = s.rbegin(); it != s.rend(); ++it) {
            if (!(it->a > 1e-6)) continue;
            a += it->a * it->z * it->z.transpose();
            b += it->a * it->z * it->y;
            weight += it->a;
        }
        a += 1 / prior * Eigen::Matrix4d::Identity();  // the prior P = prior * I
        const Eigen::Vector4d theta = a.ldlt().solve(b);
        EXPECT_NEAR(reg->channel_value(k, probe), theta.dot(probe), 1e-9) << "channel " << k;
        EXPECT_NEAR(reg->channel_weight(k), weight, 1e-9) << "channel " << k;
    }
}

TEST(LocalRegression, AChannelThatNeverTrainedDefersToTheAssociation) {
    auto reg = regression(0.0, 10.0);
    // Trained only around y = +0.5: the channels near -0.5 know nothing.
    for (int n = 0; n < 500; ++n) {
        const Eigen::Vector4d z(1.0, 0.1 * (n % 7), 0.0, 0.0);
        ASSERT_TRUE(reg->train(z, 0.5, output_from<double, kK>(kOut.encode(0.5))));
    }
    const Eigen::Vector4d z(1.0, 0.3, 0.0, 0.0);
    const ch::Dense<double, kK> at_left = kOut.encode_dense(-0.5);
    const auto left = ch::decode_local<1>(kOut.layout(), at_left).strongest();
    EXPECT_DOUBLE_EQ(reg->refine(left, at_left, z, -0.5), -0.5);
    // Where it trained a lot, the regression speaks; the association (here a wrong 0) only
    // weighs in through the window's outer channels, which trained less.
    const ch::Dense<double, kK> at_right = kOut.encode_dense(0.5);
    const auto right = ch::decode_local<1>(kOut.layout(), at_right).strongest();
    const double v = reg->refine(right, at_right, z, 0.0);
    EXPECT_GT(v, 0.4);
    EXPECT_LT(v, 0.5);
}

TEST(LocalRegression, AFewSamplesMoveTheValueOnlyPartWayFromTheAssociation) {
    auto reg = regression(0.0, 10.0);
    const Eigen::Vector4d z(1.0, 0.0, 0.0, 0.0);
    const auto u = output_from<double, kK>(kOut.encode(0.0));
    for (int n = 0; n < 2; ++n) ASSERT_TRUE(reg->train(z, 0.2, u));
    const ch::Dense<double, kK> pred = kOut.encode_dense(0.0);
    const auto mode = ch::decode_local<1>(kOut.layout(), pred).strongest();
    const double v = reg->refine(mode, pred, z, 0.0);
    EXPECT_GT(v, 0.0);  // it moves towards what it was taught ...
    EXPECT_LT(v, 0.1);  // ... but two samples do not outweigh the association
}

constexpr double kDrift = 1e-6;

TEST(LocalRegression, DriftFollowsAChangeAndNeverWindsUp) {
    // 10^4 samples that all look alike (one direction of the features), then the answer changes.
    auto reg = regression(kDrift, 10.0);
    const Eigen::Vector4d z(1.0, 0.4, 0.7, 0.2);
    const auto u = output_from<double, kK>(kOut.encode(0.0));
    const int k = kOut.encode(0.0).first + 1;
    for (int n = 0; n < 10'000; ++n) ASSERT_TRUE(reg->train(z, 0.2, u));
    // Directions the data never excites keep at most their prior variance: no wind-up.
    EXPECT_LE(reg->covariance(k).trace(), 4 * 10.0 * (1 + 1e-9));
    EXPECT_GT(reg->covariance(k).trace(), 3 * 10.0 * (1 - 1e-6));
    for (int n = 0; n < 3'000; ++n) ASSERT_TRUE(reg->train(z, -0.2, u));
    EXPECT_NEAR(reg->channel_value(k, z), -0.2, 0.03);
    // Without forgetting the old answer still dominates.
    auto rigid = regression(0.0, 10.0);
    for (int n = 0; n < 10'000; ++n) ASSERT_TRUE(rigid->train(z, 0.2, u));
    for (int n = 0; n < 3'000; ++n) ASSERT_TRUE(rigid->train(z, -0.2, u));
    EXPECT_GT(rigid->channel_value(k, z), 0.05);
}

}  // namespace
}  // namespace solar::learn::test
