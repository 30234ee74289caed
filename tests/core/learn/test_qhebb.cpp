// qHebb: equals the dense reference; priors, reinforcement, self-assessment, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <solar/learn/learn.hpp>

#include "dense_reference.hpp"

namespace solar::learn::test {
namespace {

namespace ch = solar::channels;

// Input: 4 "pixels" of 10 channels each; output: 7 channels over [-1, 1].
constexpr int kPix = 4, kPixCh = 10, kM = kPix * kPixCh, kK = 7;
using Learner = QHebb<kM, kK, double>;
using In = SparseInput<double, kM, 3 * kPix>;
using Out = SparseOutput<double, kK>;
const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<double, kPixCh>> kPixEnc({0.0, 1.0});
const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<double, kK>> kOutEnc({-1.0, 1.0});

In features(const std::array<double, kPix>& x) {
    In in;
    for (int p = 0; p < kPix; ++p)
        in.add(kPixEnc.encode(x[static_cast<std::size_t>(p)]), p * kPixCh);
    return in;
}
DenseQHebb::Sparse as_pairs(const auto& s) {
    DenseQHebb::Sparse out;
    for (int i = 0; i < s.count; ++i)
        out.emplace_back(s.index[static_cast<std::size_t>(i)],
                         s.value[static_cast<std::size_t>(i)]);
    return out;
}

// A floor leaves out a code's far tail (the road features' kCodeFloor): values at or below it are
// gone, those up to twice it taper to 0, the rest stay; the entries still follow the coded value
// continuously (a hard cut would jump by the floor where the float and fixed-point features
// disagree on which side of it a value lies).
TEST(SparseInput, AFloorLeavesOutACodesFarTailAndStaysContinuous) {
    constexpr double kFloor = 0.05;
    using One = SparseInput<double, kPixCh, 3>;
    const auto dense = [](const One& in) {
        std::array<double, kPixCh> d{};
        for (int e = 0; e < in.count; ++e)
            d[static_cast<std::size_t>(in.index[static_cast<std::size_t>(e)])] =
                in.value[static_cast<std::size_t>(e)];
        return d;
    };
    int dropped = 0, tapered = 0;
    double step = 0, step_without = 0;  // the largest change between neighbouring values
    std::array<double, kPixCh> last{}, last_without{};
    constexpr int kSteps = 20000;
    for (int i = 0; i <= kSteps; ++i) {
        const double x = i / static_cast<double>(kSteps);
        const auto code = kPixEnc.encode(x);
        One with, without;
        with.add(code, 0, kFloor);
        without.add(code, 0);
        ASSERT_TRUE(with.valid);
        const auto d = dense(with), plain = dense(without);
        for (int k = 0; k < code.kActive; ++k) {
            const double w = code.weight[static_cast<std::size_t>(k)];
            const double got = d[static_cast<std::size_t>(code.index(k))];
            if (w >= 2 * kFloor) {
                EXPECT_DOUBLE_EQ(got, w) << x;
            } else if (w <= kFloor) {
                EXPECT_EQ(got, 0.0) << x;
                dropped += w > 0 ? 1 : 0;
            } else {
                EXPECT_NEAR(got, 2 * (w - kFloor), 1e-12) << x;
                ++tapered;
            }
        }
        if (i > 0)
            for (std::size_t c = 0; c < d.size(); ++c) {
                step = std::max(step, std::abs(d[c] - last[c]));
                step_without = std::max(step_without, std::abs(plain[c] - last_without[c]));
            }
        last = d, last_without = plain;
    }
    EXPECT_GT(dropped, 0);
    EXPECT_GT(tapered, 0);
    // At most the taper's slope (2) times the code's own; a cut would jump by the floor.
    EXPECT_LE(step, 2 * step_without + 1e-12);
    EXPECT_LT(step, kFloor / 4);
    // Without a floor every value is kept as it is; a bad value (NaN, infinite, negative, even a
    // tiny negative one inside the tail) is refused with or without one.
    One plain;
    const auto code = kPixEnc.encode(0.37);
    plain.add(code, 0);
    ASSERT_EQ(plain.count, 3);
    for (int k = 0; k < 3; ++k)
        EXPECT_EQ(plain.value[static_cast<std::size_t>(k)],
                  code.weight[static_cast<std::size_t>(k)]);
    for (const double bad :
         {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
          -std::numeric_limits<double>::infinity(), -0.01, -1e-9})
        for (const double floor : {0.0, kFloor}) {
            auto c = code;
            c.weight[1] = bad;
            One refused;
            refused.add(c, 0, floor);
            EXPECT_FALSE(refused.valid) << bad << " with the floor at " << floor;
        }
}

class EquivalenceTest : public ::testing::TestWithParam<double> {};

TEST_P(EquivalenceTest, SparseLazyLearnerEqualsTheDenseReference) {
    const double q = GetParam();
    Params p;
    p.q = q;
    p.gamma = 0.05;
    auto learner = std::make_unique<Learner>();
    ASSERT_TRUE(learner->reset(p));
    DenseQHebb ref(kK, kM, q, p.gamma);
    std::mt19937_64 rng(42);
    std::uniform_real_distribution<double> unit(0.0, 1.0), out(-1.0, 1.0);
    for (int n = 0; n < 10000; ++n) {
        // Inputs vary in a small region so some columns are refreshed often, others rarely.
        std::array<double, kPix> x{};
        for (double& xi : x) xi = unit(rng) * (n % 3 == 0 ? 1.0 : 0.3);
        const In v = features(x);
        const Out u = output_from<double, kK>(kOutEnc.encode(out(rng)));
        ASSERT_EQ(learner->update(v, u), Result::kOk);
        ref.update(as_pairs(v), as_pairs(u));
    }
    EXPECT_GE(learner->renormalisations(), 5u);  // the lazy scale was folded back several times
    const double cmax = ref.c.cwiseAbs().maxCoeff();
    double worst = 0;
    for (int k = 0; k < kK; ++k)
        for (int j = 0; j < kM; ++j)
            worst = std::max(worst, std::abs(learner->linkage(k, j) - ref.c(k, j)));
    EXPECT_LE(worst, 1e-9 * cmax) << "q=" << q;
    const In probe = features({0.1, 0.2, 0.25, 0.05});
    ch::Dense<double, kK> u;
    ASSERT_TRUE(learner->predict(probe, u));
    const Eigen::VectorXd r = ref.predict(as_pairs(probe));
    for (int k = 0; k < kK; ++k) EXPECT_NEAR(u(k), r(k), 1e-9 * r.cwiseAbs().maxCoeff());
}

INSTANTIATE_TEST_SUITE_P(Q, EquivalenceTest, ::testing::Values(1.0, 2.0, 4.0, 8.0, 3.5));

// The fork task: x anywhere, y = -0.5 or +0.5; the inputs carry no hint of which.
std::unique_ptr<Learner> train_fork(int samples, unsigned seed) {
    auto learner = std::make_unique<Learner>();
    Params p;
    p.gamma = 0.01;
    learner->reset(p);
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (int n = 0; n < samples; ++n) {
        const double x = unit(rng);
        const double y = unit(rng) < 0.5 ? -0.5 : 0.5;
        learner->update(features({x, x, x, x}), output_from<double, kK>(kOutEnc.encode(y)));
    }
    return learner;
}

TEST(QHebbPrior, APriorPicksTheModeItFavoursAndNeverInventsOne) {
    const auto learner = train_fork(3000, 1);
    ch::Dense<double, kK> u;
    ASSERT_TRUE(learner->predict(features({0.4, 0.4, 0.4, 0.4}), u));
    const auto& layout = kOutEnc.layout();
    const auto plain = select_mode<3>(layout, u);
    ASSERT_EQ(plain.modes.count, 2);  // both branches, never their average
    const auto left = prior_side(layout, true, 0.0, 0.2);
    const auto right = prior_side(layout, false, 0.0, 0.2);
    const auto middle = prior_towards(layout, 0.0, 0.15);
    const auto l = select_mode<3>(layout, u, &left);
    const auto r = select_mode<3>(layout, u, &right);
    const auto m = select_mode<3>(layout, u, &middle);
    EXPECT_NEAR(l.mode().value, -0.5, 0.05);
    EXPECT_NEAR(r.mode().value, 0.5, 0.05);
    // A prior for straight ahead, where the data has nothing: it still chooses a branch.
    EXPECT_NEAR(std::abs(m.mode().value), 0.5, 0.05);
    // The chosen value is the data's, not pulled by the prior.
    EXPECT_DOUBLE_EQ(l.mode().value, plain.modes[l.chosen].value);
}

TEST(QHebbPrior, WhereTwoBranchesMergeTheWeightedModeLeansToThePriorsSide) {
    // Two values about one channel spacing apart decode as one merged mode between them; û ⊙ prior
    // leans to the side the prior names, and stays inside what the data supports.
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<double, 15>> enc({-1.0, 1.0});
    const ch::Dense<double, 15> u =
        ch::to_dense(enc.encode(-0.08)) + ch::to_dense(enc.encode(0.08));
    const auto& layout = enc.layout();
    const auto plain = select_mode<3>(layout, u);
    ASSERT_EQ(plain.modes.count, 1);
    EXPECT_NEAR(plain.mode().value, 0.0, 1e-9);
    EXPECT_FALSE(plain.weighted.has_value());
    const auto left_p = prior_side(layout, false, 0.0, 0.15);
    const auto right_p = prior_side(layout, true, 0.0, 0.15);
    const auto l = select_mode<3>(layout, u, &left_p);
    const auto r = select_mode<3>(layout, u, &right_p);
    ASSERT_TRUE(l.weighted && r.weighted);
    EXPECT_GT(l.weighted->value, 0.03);
    EXPECT_LT(r.weighted->value, -0.03);
    EXPECT_LT(l.weighted->value, 0.08 + 0.15);             // within the support of the data
    EXPECT_DOUBLE_EQ(l.mode().value, plain.mode().value);  // the data mode itself is unchanged
}

TEST(QHebbReinforcement, NegativeFeedbackLowersThePunishedModePositiveRaisesIt) {
    auto learner = train_fork(2000, 2);
    const In v = features({0.6, 0.6, 0.6, 0.6});
    const auto& layout = kOutEnc.layout();
    auto evidence_at = [&](double y) {
        ch::Dense<double, kK> u;
        learner->predict(v, u);
        for (const auto& mode : ch::decode_local<3>(layout, u))
            if (std::abs(mode.value - y) < 0.1) return mode.evidence;
        return 0.0;
    };
    const double left0 = evidence_at(-0.5), right0 = evidence_at(0.5);
    ASSERT_GT(left0, 0);
    ASSERT_GT(right0, 0);
    const Out punished = output_from<double, kK>(kOutEnc.encode(-0.5));
    ASSERT_EQ(learner->reinforce(v, punished, false), Result::kOk);
    EXPECT_LT(evidence_at(-0.5), left0);
    // The other branch shares one channel with the punished one; it keeps its support.
    EXPECT_GT(evidence_at(0.5), 0.99 * right0);
    const double left1 = evidence_at(-0.5);
    ASSERT_EQ(learner->reinforce(v, punished, true), Result::kOk);
    EXPECT_GT(evidence_at(-0.5), left1);
}

TEST(QHebbSelfAssessment, MatchIsHighOnSeenPairsAndLowOnUnseenOnes) {
    auto learner = std::make_unique<Learner>();
    learner->reset(Params{});
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> unit(0.0, 0.5);
    // Seen: inputs in [0, 0.5] with the action y = 2x - 0.5.
    for (int n = 0; n < 3000; ++n) {
        const double x = unit(rng);
        learner->update(features({x, x, 1 - x, x}),
                        output_from<double, kK>(kOutEnc.encode(2 * x - 0.5)));
    }
    auto match = [&](double x, double y) {
        return learner->match(features({x, x, 1 - x, x}),
                              output_from<double, kK>(kOutEnc.encode(y)));
    };
    const double seen = match(0.3, 0.1);
    EXPECT_GT(seen, 0.8);
    EXPECT_LT(match(0.3, -0.9), 0.4);  // seen input, an action never taken with it
    EXPECT_LT(match(0.95, 0.9), 0.4);  // an input never seen
    const auto a = learner->assess(features({0.3, 0.3, 0.7, 0.3}),
                                   output_from<double, kK>(kOutEnc.encode(0.1)), 0.95);
    EXPECT_TRUE(a.may_self_reinforce);
    EXPECT_FALSE(a.should_ask);
    const auto b = learner->assess(features({0.95, 0.95, 0.05, 0.95}),
                                   output_from<double, kK>(kOutEnc.encode(0.9)), 0.95);
    EXPECT_FALSE(b.may_self_reinforce);
    EXPECT_TRUE(b.should_ask);
}

TEST(QHebbBadInput, NanAndInfFeaturesNeverReachTheLinkage) {
    auto learner = std::make_unique<Learner>();
    learner->reset(Params{});
    const Out u = output_from<double, kK>(kOutEnc.encode(0.2));
    In nan_value;
    nan_value.push(3, std::nan(""));
    In inf_value;
    inf_value.push(3, INFINITY);
    In nan_code;
    nan_code.add(kPixEnc.encode(std::nan("")), 0);
    In negative;
    negative.push(1, -0.5);
    In out_of_bounds;
    out_of_bounds.push(kM, 1.0);
    for (const In* bad : {&nan_value, &inf_value, &nan_code, &negative, &out_of_bounds}) {
        EXPECT_FALSE(bad->valid);
        EXPECT_EQ(learner->update(*bad, u), Result::kRejectedInput);
        EXPECT_EQ(learner->reinforce(*bad, u, false), Result::kRejectedInput);
        ch::Dense<double, kK> pred;
        EXPECT_FALSE(learner->predict(*bad, pred));
        EXPECT_TRUE(pred.isZero());
    }
    EXPECT_EQ(learner->rejected(), 10u);
    EXPECT_EQ(learner->samples(), 0u);
    for (int k = 0; k < kK; ++k)
        for (int j = 0; j < kM; ++j) EXPECT_EQ(learner->linkage(k, j), 0.0);
    Out bad_out;
    bad_out.push(0, std::nan(""));
    EXPECT_EQ(learner->update(features({0.1, 0.1, 0.1, 0.1}), bad_out), Result::kRejectedOutput);
    Params broken;
    broken.q = -1;
    EXPECT_FALSE(learner->reset(broken));
    EXPECT_EQ(learner->params().q, 4.0);
}

template <class L = Learner>
std::unique_ptr<L> divergence_learner(int power = 1) {
    Params p;
    p.weighting = Weighting::kDivergence;
    p.divergence_power = power;
    auto learner = std::make_unique<L>();
    EXPECT_TRUE(learner->reset(p));
    return learner;
}

TEST(QHebbWeighting, DivergenceWeightsInformativeColumnsOverUninformativeOnes) {
    // Pixel 0 tells the output; pixel 1 is always the same (sky): its column is the marginal.
    auto learner = divergence_learner();
    std::mt19937_64 rng(4);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (int n = 0; n < 3000; ++n) {
        const double x = unit(rng);
        learner->update(features({x, 0.5, 0.5, 0.5}),
                        output_from<double, kK>(kOutEnc.encode(2 * x - 1)));
    }
    const int informative = kPixEnc.encode(0.5).first + 1;  // a channel of pixel 0
    const int sky = kPixCh + kPixEnc.encode(0.5).first + 1;
    EXPECT_GT(learner->column_weight(informative), 5 * learner->column_weight(sky));
}

TEST(QHebbWeighting, DivergenceStillPredictsAnOutputThatHasNeverChanged) {
    // A car that has only ever driven at one speed: every column is the output marginal, so all
    // KL weights are 0. The prediction must still be that speed, not empty.
    auto learner = divergence_learner();
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const Out speed = output_from<double, kK>(kOutEnc.encode(0.3));
    for (int n = 0; n < 500; ++n)
        learner->update(features({unit(rng), unit(rng), unit(rng), unit(rng)}), speed);
    const In v = features({0.2, 0.4, 0.6, 0.8});
    for (int e = 0; e < v.count; ++e)
        EXPECT_NEAR(learner->column_weight(v.index[static_cast<std::size_t>(e)]), 0.0, 1e-9);
    Learner::Output u;
    ASSERT_TRUE(learner->predict(v, u));
    const auto modes = ch::decode_local<1>(kOutEnc.layout(), u);
    ASSERT_FALSE(modes.empty());
    EXPECT_NEAR(modes.strongest().value, 0.3, 1e-6);
}

}  // namespace
}  // namespace solar::learn::test

namespace solar::learn::test {
namespace {

// Laps of a varied mapping, then a long stretch of one constant output seen by some inputs
// only (a car holding full left on a long bend): the output marginal moves, and columns the
// stretch never touched keep their old content.
template <class L>
void laps_then_constant_left(L& learner, int laps_n = 3000, int left_n = 1500) {
    std::mt19937_64 rng(6);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (int n = 0; n < laps_n; ++n) {
        const double x = unit(rng);
        learner.update(features({x, 1 - x, 0.5 * x, unit(rng)}),
                       output_from<double, kK>(kOutEnc.encode(2 * x - 1)));
    }
    for (int n = 0; n < left_n; ++n) {
        const double x = 0.2 * unit(rng);
        learner.update(features({x, 1 - x, 0.5 * x, unit(rng)}),
                       output_from<double, kK>(kOutEnc.encode(-0.9)));
    }
}

DenseQHebb dense_of(const Learner& l) {
    DenseQHebb d(kK, kM, l.params().q, l.params().gamma);
    for (int k = 0; k < kK; ++k)
        for (int j = 0; j < kM; ++j) d.c(k, j) = l.linkage(k, j);
    return d;
}

TEST(QHebbWeighting, DivergenceWeightsAreTheKlDivergenceFromTheCurrentMarginal) {
    // To the power divergence_power: 1 is the divergence itself, 3 its cube.
    for (const int power : {1, 3}) {
        auto learner = divergence_learner(power);
        laps_then_constant_left(*learner);
        const DenseQHebb ref = dense_of(*learner);
        int columns = 0;
        for (int j = 0; j < kM; ++j) {
            const double w = std::pow(ref.divergence(j), power);
            EXPECT_GE(learner->column_weight(j), 0.0) << j;
            EXPECT_NEAR(learner->column_weight(j), w, 1e-9 + 1e-9 * w)
                << "column " << j << ", power " << power;
            columns += ref.c.col(j).sum() > 0 ? 1 : 0;
        }
        EXPECT_GT(columns, 20);
    }
}

TEST(QHebbWeighting, TheCubedDivergenceLetsAFewSpecificInputsOutvoteManyGenericOnes) {
    // Forty pixels show the road, whose course says a little about the steering; one (an
    // obstacle's cell) is seen only while the teacher steers full left around it, whatever the
    // road does. With the obstacle in view the plain divergence still follows the road (forty
    // weak votes outweigh one strong one), its cube the obstacle's lesson.
    constexpr int kRoadPix = 40;
    using Wide = QHebb<(kRoadPix + 1) * kPixCh, kK, double>;
    const auto view = [](bool obstacle, double road_steer) {
        SparseInput<double, (kRoadPix + 1) * kPixCh, 3 * (kRoadPix + 1)> v;
        for (int px = 0; px < kRoadPix; ++px)
            v.add(kPixEnc.encode(0.5 + 0.4 * road_steer), px * kPixCh);
        v.add(kPixEnc.encode(obstacle ? 0.95 : 0.05), kRoadPix * kPixCh);
        return v;
    };
    std::vector<double> chosen;
    for (const int power : {1, 3}) {
        auto learner = divergence_learner<Wide>(power);
        std::mt19937_64 rng(8);
        std::uniform_real_distribution<double> unit(-0.5, 0.5);
        for (int n = 0; n < 3000; ++n) {
            const bool obstacle = n % 20 == 0;
            const double road_steer = unit(rng);
            const double steer = obstacle ? 0.8 : road_steer;
            learner->update(view(obstacle, road_steer),
                            output_from<double, kK>(kOutEnc.encode(steer)));
        }
        Wide::Output u;
        ASSERT_TRUE(learner->predict(view(true, 0.0), u));
        const auto modes = ch::decode_local<2>(kOutEnc.layout(), u);
        ASSERT_FALSE(modes.empty());
        chosen.push_back(modes.strongest().value);
    }
    EXPECT_NEAR(chosen[0], 0.0, 0.15);  // plain: the road's course
    EXPECT_NEAR(chosen[1], 0.8, 0.15);  // cubed: the obstacle's lesson
}

TEST(QHebbWeighting, APredictionWithAnotherPowerIsThatOfALearnerWithIt) {
    // The same lessons in a power-3 and a power-1 learner: asked with power 1, the cubed one
    // predicts exactly what the plain one does, and the reverse; a power outside 1..8 is
    // refused (û = 0), and set_divergence_power changes what predict uses from then on.
    auto cubed = divergence_learner(3);
    auto plain = divergence_learner(1);
    for (Learner* l : {cubed.get(), plain.get()}) laps_then_constant_left(*l);
    const auto v = features({0.3, 0.7, 0.15, 0.5});
    Learner::Output a, b;
    ASSERT_TRUE(cubed->predict(v, a, 1));
    ASSERT_TRUE(plain->predict(v, b));
    EXPECT_EQ(a, b);
    ASSERT_TRUE(plain->predict(v, a, 3));
    ASSERT_TRUE(cubed->predict(v, b));
    EXPECT_EQ(a, b);
    ASSERT_TRUE(plain->predict(v, b, 1));
    EXPECT_NE(a, b);  // the power changes the vote here
    for (const int bad : {0, kMaxDivergencePower + 1, -1}) {
        EXPECT_FALSE(cubed->predict(v, a, bad)) << bad;
        EXPECT_TRUE(a.isZero()) << bad;
        EXPECT_FALSE(cubed->set_divergence_power(bad)) << bad;
    }
    EXPECT_EQ(cubed->params().divergence_power, 3);
    ASSERT_TRUE(cubed->set_divergence_power(1));
    EXPECT_EQ(cubed->params().divergence_power, 1);
    ASSERT_TRUE(cubed->predict(v, a));
    ASSERT_TRUE(plain->predict(v, b));
    EXPECT_EQ(a, b);
}

TEST(QHebb, SlowerRatesSetAfterwardsWearEarlierLessonsDownLess) {
    // Two learners taught the same first half at rate 0.002; then one is given 0.0005 and both
    // learn a second half that shares pixel 0 with the first but says the opposite: the one
    // whose rate was set forgets the first half less (the second half's lessons weigh less).
    // Rates Params refuses leave the learner as it was.
    Params fast;
    fast.gamma = 0.002;
    Params slow = fast;
    slow.gamma = 0.0005;
    auto changed = std::make_unique<Learner>(), kept = std::make_unique<Learner>();
    ASSERT_TRUE(changed->reset(fast));
    ASSERT_TRUE(kept->reset(fast));
    const auto first = features({0.2, 0.2, 0.2, 0.2}), second = features({0.2, 0.8, 0.8, 0.8});
    const auto left = output_from<double, kK>(kOutEnc.encode(0.7));
    const auto right = output_from<double, kK>(kOutEnc.encode(-0.7));
    for (Learner* l : {changed.get(), kept.get()})
        for (int n = 0; n < 2000; ++n) l->update(first, left);
    ASSERT_TRUE(changed->set_rates(slow.gamma, slow.gamma_positive, slow.gamma_negative));
    EXPECT_EQ(changed->params(), slow);
    for (Learner* l : {changed.get(), kept.get()})
        for (int n = 0; n < 2000; ++n) l->update(second, right);
    // The first view shares pixel 0 with the second: what is left of "left" there.
    Learner::Output a, b;
    ASSERT_TRUE(changed->predict(first, a));
    ASSERT_TRUE(kept->predict(first, b));
    const auto ma = ch::decode_local<2>(kOutEnc.layout(), a);
    const auto mb = ch::decode_local<2>(kOutEnc.layout(), b);
    ASSERT_FALSE(ma.empty());
    ASSERT_FALSE(mb.empty());
    EXPECT_NEAR(ma.strongest().value, 0.7, 0.05);  // the slower rate still knows it
    EXPECT_GT(a(kOutEnc.encode(0.7).first + 1), 1.5 * b(kOutEnc.encode(0.7).first + 1));
    for (const double bad : {0.0, -0.1, 1.0}) {
        EXPECT_FALSE(changed->set_rates(bad, 0.01, 0.01)) << bad;
        EXPECT_FALSE(changed->set_rates(0.001, bad > 0.5 ? bad : -0.1, 0.01)) << bad;
    }
    EXPECT_FALSE(changed->set_rates(0.001, 0.01, 1.5));  // γ⁻ above 1
    EXPECT_FALSE(changed->set_rates(0.001, 0.01, -0.1));
    EXPECT_EQ(changed->params(), slow);
}

TEST(QHebbWeighting, WeightedPredictionsEqualTheDenseReference) {
    for (const Weighting w : {Weighting::kDivergence, Weighting::kCoherence}) {
        Params p;
        p.weighting = w;
        p.coherence_power = 3;
        p.divergence_power = 2;
        auto learner = std::make_unique<Learner>();
        ASSERT_TRUE(learner->reset(p));
        laps_then_constant_left(*learner);
        const DenseQHebb ref = dense_of(*learner);
        for (const double x : {0.05, 0.3, 0.6, 0.9}) {
            const In probe = features({x, 1 - x, 0.5 * x, 0.4});
            ch::Dense<double, kK> u;
            ASSERT_TRUE(learner->predict(probe, u));
            const Eigen::VectorXd r = ref.predict_weighted(as_pairs(probe), [&](int j) {
                return w == Weighting::kDivergence ? std::pow(ref.divergence(j), 2)
                                                   : ref.coherence(j, 3);
            });
            // Relative to the unweighted vote: weights near 0 are differences of close numbers.
            const double scale = ref.predict(as_pairs(probe)).cwiseAbs().maxCoeff();
            for (int k = 0; k < kK; ++k)
                EXPECT_NEAR(u(k), r(k), 1e-9 * scale)
                    << "weighting " << static_cast<int>(w) << " x " << x << " k " << k;
        }
    }
}

TEST(QHebbCaches, FloatMarginalAndGramStayExactOverATenthOfAMillionUpdates) {
    // Float caches updated by small increments drift (biased rounding); every renormalisation
    // must leave them equal to what the linkage itself says.
    using FloatLearner = QHebb<kM, kK, float>;
    auto learner = std::make_unique<FloatLearner>();
    Params p;
    p.gamma = 0.002;
    p.weighting = Weighting::kDivergence;
    ASSERT_TRUE(learner->reset(p));
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<float, kPixCh>> pix({0.f, 1.f});
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<float, kK>> out({-1.f, 1.f});
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<float> unit(0.f, 1.f);
    double worst_marginal = 0, worst_gram = 0;
    std::uint64_t renorms = 0;
    for (int n = 0; n < 100'000; ++n) {
        SparseInput<float, kM, 3 * kPix> v;
        const float x = unit(rng);
        for (int px = 0; px < kPix; ++px)
            v.add(pix.encode(px % 2 ? x : 0.3f * unit(rng)), px * kPixCh);
        ASSERT_EQ(learner->update(v, output_from<float, kK>(out.encode(2 * x - 1))), Result::kOk);
        if (learner->renormalisations() == renorms) continue;
        renorms = learner->renormalisations();
        for (int k = 0; k < kK; ++k) {
            double m = 0, g = 0;
            for (int j = 0; j < kM; ++j) {
                const double c = static_cast<double>(learner->linkage(k, j));
                m += c, g += c * c;
            }
            worst_marginal = std::max(
                worst_marginal, std::abs(static_cast<double>(learner->output_marginal(k)) - m) /
                                    std::max(m, 1e-30));
            worst_gram =
                std::max(worst_gram, std::abs(static_cast<double>(learner->output_gram(k, k)) - g) /
                                         std::max(g, 1e-30));
        }
    }
    EXPECT_GE(renorms, 5u);
    EXPECT_LT(worst_marginal, 1e-5);
    EXPECT_LT(worst_gram, 1e-5);
}

TEST(QHebbParams, ARenormalisationThresholdThatWouldOverflowTheScalarIsRefused) {
    auto f = std::make_unique<QHebb<kM, kK, float>>();
    Params p;
    p.renormalise_below = 1e-40;  // 1 / s overflows float long before
    EXPECT_FALSE(f->reset(p));
    p.q = 1;
    p.renormalise_below = 1e-16;  // q = 1: the Gram matrix holds 1 / s² terms
    EXPECT_FALSE(f->reset(p));
    EXPECT_TRUE(std::make_unique<Learner>()->reset(p));  // double holds them
    p.renormalise_below = 1e-9;
    EXPECT_TRUE(f->reset(p));
}

}  // namespace
}  // namespace solar::learn::test

namespace solar::learn::test {
namespace {

TEST(QHebbSelfAssessment, MatchIsTheCosineOfTheInputWithTheExpectedInputFromTheLinkage) {
    auto learner = train_fork(2000, 8);
    for (const auto& [x, y] : {std::pair{0.3, -0.5}, {0.7, 0.5}, {0.5, 0.1}, {0.9, -0.9}}) {
        const In v = features({x, x, x, x});
        const Out a = output_from<double, kK>(kOutEnc.encode(y));
        // v̂ = Σ_k a_k C(k, :) / ‖C(k, :)‖, written out from the linkage.
        Eigen::VectorXd vhat = Eigen::VectorXd::Zero(kM);
        for (int o = 0; o < a.count; ++o) {
            const int k = a.index[static_cast<std::size_t>(o)];
            Eigen::VectorXd row(kM);
            for (int j = 0; j < kM; ++j) row(j) = learner->linkage(k, j);
            if (row.norm() > 0) vhat += a.value[static_cast<std::size_t>(o)] * row / row.norm();
        }
        const Eigen::VectorXd dense_v = DenseQHebb::dense(as_pairs(v), kM);
        const double cosine =
            std::clamp(vhat.dot(dense_v) / (vhat.norm() * dense_v.norm()), 0.0, 1.0);
        EXPECT_NEAR(learner->match(v, a), cosine, 1e-9) << x << " " << y;
    }
}

// The drive loop takes the self-assessment from the projection its steering prediction filled
// (one pass over the input's columns): the same prediction, and exactly the match of the input.
TEST(QHebbSelfAssessment, TheMatchFromAPredictionsProjectionIsTheMatchOfItsInput) {
    auto learner = train_fork(2000, 8);
    for (const auto& [x, y] : {std::pair{0.3, -0.5}, {0.7, 0.5}, {0.5, 0.1}, {0.9, -0.9}}) {
        const In v = features({x, 0.2, x, 1 - x});
        const Out a = output_from<double, kK>(kOutEnc.encode(y));
        Learner::Output plain, fused;
        Learner::Projection projection;
        ASSERT_TRUE(learner->predict(v, plain));
        ASSERT_TRUE(learner->predict(v, fused, learner->params().divergence_power, &projection));
        EXPECT_EQ(fused, plain);
        EXPECT_TRUE(projection.valid);
        EXPECT_EQ(learner->match(projection, a), learner->match(v, a)) << x << " " << y;
        EXPECT_GT(learner->match(projection, a), 0.0);
    }
    // A refused input projects to nothing: its match is 0, as the input's own.
    In refused = features({0.5, 0.5, 0.5, 0.5});
    refused.valid = false;
    Learner::Output u;
    Learner::Projection projection;
    EXPECT_FALSE(learner->predict(refused, u, 1, &projection));
    EXPECT_FALSE(projection.valid);
    EXPECT_EQ(learner->match(projection, output_from<double, kK>(kOutEnc.encode(0.1))), 0.0);
}

// The same for the drive's kind of learner (float, 15 outputs, the cubed KL weights; SIMD
// packets where the machine has them), whose weights are the cubed divergence of each column
// from the marginal, and 0 for a column never seen.
TEST(QHebbSelfAssessment, TheDrivesKindOfLearnerMatchesFromItsPredictionToo) {
    constexpr int kOut = 15;
    using FloatLearner = QHebb<kM, kOut, float>;
    using FloatIn = SparseInput<float, kM, 3 * kPix>;
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<float, kPixCh>> pix({0.f, 1.f});
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<float, kOut>> out({-1.f, 1.f});
    auto in = [&](float x0, float x1) {
        FloatIn v;
        v.add(pix.encode(x0), 0);
        v.add(pix.encode(x1), kPixCh);
        v.add(pix.encode(1 - x0), 2 * kPixCh);  // the fourth pixel is never seen
        return v;
    };
    auto learner = std::make_unique<FloatLearner>();
    Params p;
    p.weighting = Weighting::kDivergence;
    p.divergence_power = 3;
    p.gamma = 0.01;
    ASSERT_TRUE(learner->reset(p));
    std::mt19937_64 rng(4);
    std::uniform_real_distribution<float> unit(0.f, 1.f);
    for (int n = 0; n < 2000; ++n) {
        const float x = unit(rng), x1 = unit(rng);
        learner->update(in(x, x1), output_from<float, kOut>(out.encode(x < 0.5f ? -0.5f : 0.5f)));
    }
    double total = 0;
    for (int k = 0; k < kOut; ++k) total += static_cast<double>(learner->output_marginal(k));
    for (int j = 0; j < kM; ++j) {
        double sum = 0, kl = 0;
        for (int k = 0; k < kOut; ++k) sum += static_cast<double>(learner->linkage(k, j));
        for (int k = 0; k < kOut; ++k) {
            const double pk = static_cast<double>(learner->linkage(k, j)) / sum,
                         mk = static_cast<double>(learner->output_marginal(k)) / total;
            if (pk > 0) kl += pk * std::log(pk / mk);
        }
        const double expected = sum > 0 ? std::pow(std::max(kl, 0.0), 3) : 0.0;
        EXPECT_NEAR(static_cast<double>(learner->column_weight(j)), expected, 1e-4 * (1 + expected))
            << j;
        if (j >= 3 * kPixCh) {
            EXPECT_EQ(learner->column_weight(j), 0.f) << j;
        }
    }
    for (const auto& [x, y] : {std::pair{0.2f, -0.5f}, {0.8f, 0.5f}, {0.45f, -0.4f}}) {
        const FloatIn v = in(x, 0.3f);
        const auto a = output_from<float, kOut>(out.encode(y));
        FloatLearner::Output plain, fused;
        FloatLearner::Projection projection;
        ASSERT_TRUE(learner->predict(v, plain));
        ASSERT_TRUE(learner->predict(v, fused, 3, &projection));
        EXPECT_EQ(fused, plain);
        // t = C v under the lazy scale, every output channel of it.
        const double root_scale = std::pow(static_cast<double>(learner->scale()), 0.25);
        for (int k = 0; k < kOut; ++k) {
            double cv = 0;
            for (int e = 0; e < v.count; ++e)
                cv +=
                    static_cast<double>(v.value[static_cast<std::size_t>(e)]) *
                    static_cast<double>(learner->linkage(k, v.index[static_cast<std::size_t>(e)]));
            EXPECT_NEAR(static_cast<double>(projection.t[static_cast<std::size_t>(k)]) * root_scale,
                        cv, 1e-5 * (1 + cv))
                << k;
        }
        EXPECT_EQ(learner->match(projection, a), learner->match(v, a)) << x << " " << y;
        EXPECT_GT(learner->match(projection, a), 0.f);
    }
}

TEST(QHebbPrior, StayingNearThePreviousCommandPicksTheBranchTheCarIsOn) {
    const auto learner = train_fork(3000, 9);
    ch::Dense<double, kK> u;
    ASSERT_TRUE(learner->predict(features({0.5, 0.5, 0.5, 0.5}), u));
    const auto& layout = kOutEnc.layout();
    ASSERT_EQ(select_mode<3>(layout, u).modes.count, 2);
    for (const double previous : {-0.4, 0.35}) {
        const auto prior = prior_previous(layout, previous, 0.3);
        const auto sel = select_mode<3>(layout, u, &prior);
        ASSERT_TRUE(sel.ok());
        EXPECT_NEAR(sel.mode().value, previous < 0 ? -0.5 : 0.5, 0.05) << previous;
    }
}

TEST(QHebbPrior, InTwoDimensionsThePriorPicksTheJointModeItFavours) {
    // Two joint answers (an arm's elbow up and elbow down), the weaker one favoured by a prior.
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<double, 9>> e({-1.0, 1.0});
    const auto& l = e.layout();
    const ch::Dense<double, 81> u = ch::to_dense(ch::joint(e.encode(-0.5), e.encode(0.6))) +
                                    0.6 * ch::to_dense(ch::joint(e.encode(0.4), e.encode(-0.5)));
    const auto plain = select_mode_2d<3>(l, l, u);
    ASSERT_EQ(plain.modes.count, 2);
    EXPECT_NEAR(plain.mode().value1, -0.5, 1e-9);
    EXPECT_NEAR(plain.mode().value2, 0.6, 1e-9);
    ch::Dense<double, 81> prior;
    const auto p1 = prior_towards(l, 0.5, 0.3), p2 = prior_towards(l, -0.5, 0.3);
    for (int j = 0; j < 9; ++j)
        for (int i = 0; i < 9; ++i) prior(i + 9 * j) = p1(i) * p2(j);
    const auto chosen = select_mode_2d<3>(l, l, u, &prior);
    ASSERT_TRUE(chosen.ok());
    EXPECT_NEAR(chosen.mode().value1, 0.4, 1e-9);  // the data's own value, not the prior's
    EXPECT_NEAR(chosen.mode().value2, -0.5, 1e-9);
}

// The float update's caches against a copy restored from the same D (whose caches rebuild()
// computes from scratch), with no renormalisation in between: demonstrations, self-
// reinforcement, negative feedback, and codes of three and of two outputs. The roots are the
// same bit for bit (an approximate vectorised square root would not be); the marginal, Gram
// matrix and weights within float rounding of their increments.
// Pix inputs of 3 active channels each: 3 Pix columns change per update (at 25, two full batches
// of 32 columns and a partial one).
template <int Q, int Pix = kPix>
void float_caches_match_a_rebuild(Weighting weighting) {
    constexpr int kCols = Pix * kPixCh;
    using FL = QHebb<kCols, kK, float>;
    using FIn = SparseInput<float, kCols, 3 * Pix>;
    using FOut = SparseOutput<float, kK>;
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<float, kPixCh>> pix({0.f, 1.f});
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<float, kK>> enc({-1.f, 1.f});
    Params p;
    p.q = Q;
    p.gamma = 0.05;
    p.weighting = weighting;
    p.renormalise_below = 1e-30;  // not within these 600 lessons
    auto a = std::make_unique<FL>(), b = std::make_unique<FL>();
    ASSERT_TRUE(a->reset(p));
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<float> unit(0.f, 1.f), out(-1.f, 1.f);
    for (int n = 0; n < 600; ++n) {
        FIn v;
        for (int q = 0; q < Pix; ++q) v.add(pix.encode(unit(rng) * 0.5f), q * kPixCh);
        FOut u = output_from<float, kK>(enc.encode(out(rng)));
        if (n % 5 == 4) {  // a code of two outputs
            u = FOut{};
            u.push(static_cast<int>(n % (kK - 1)), 0.7f);
            u.push(static_cast<int>(n % (kK - 1)) + 1, 0.3f);
        }
        if (n % 7 == 3)
            ASSERT_EQ(a->reinforce(v, u, false), Result::kOk);
        else if (n % 7 == 5)
            ASSERT_EQ(a->strengthen(v, u, 0.02), Result::kOk);
        else
            ASSERT_EQ(a->update(v, u), Result::kOk);
    }
    ASSERT_EQ(a->renormalisations(), 0u);
    ASSERT_TRUE(b->restore(a->params(), a->raw(), a->raw_scale(), a->samples()));
    double gram_max = 0, marginal_max = 0;
    for (int k = 0; k < kK; ++k) {
        marginal_max = std::max(marginal_max, std::abs(double(b->output_marginal(k))));
        for (int l = 0; l < kK; ++l)
            gram_max = std::max(gram_max, std::abs(double(b->output_gram(k, l))));
    }
    for (int k = 0; k < kK; ++k) {
        for (int j = 0; j < kCols; ++j)
            ASSERT_EQ(a->linkage(k, j), b->linkage(k, j)) << k << ", " << j;
        EXPECT_NEAR(a->output_marginal(k), b->output_marginal(k), 1e-5 * marginal_max) << k;
        for (int l = 0; l < kK; ++l)
            EXPECT_NEAR(a->output_gram(k, l), b->output_gram(k, l), 1e-5 * gram_max)
                << k << ", " << l;
    }
    for (int j = 0; j < kCols; ++j)
        EXPECT_NEAR(a->column_weight(j), b->column_weight(j),
                    1e-5 + 1e-4 * double(b->column_weight(j)))
            << j;
}

TEST(QHebbCaches, FloatUpdatesKeepTheCachesARebuildWouldCompute) {
    float_caches_match_a_rebuild<4>(Weighting::kDivergence);
    float_caches_match_a_rebuild<2>(Weighting::kDivergence);
    float_caches_match_a_rebuild<4>(Weighting::kNone);
    // Full batches (every element of a batch set, no padding) and the other paths through them:
    // coherence weighting, and a q without a fast path (std::pow).
    float_caches_match_a_rebuild<4, 25>(Weighting::kDivergence);
    float_caches_match_a_rebuild<4, 25>(Weighting::kCoherence);
    float_caches_match_a_rebuild<3, 25>(Weighting::kDivergence);
    float_caches_match_a_rebuild<8, 25>(Weighting::kNone);
}

}  // namespace
}  // namespace solar::learn::test
