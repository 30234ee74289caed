// qHebb in fixed point (QHebb<M, K, q16_16>, roots in uq2_14): the same template as float,
// against the dense double reference and the double learner, within stated bounds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <solar/learn/learn.hpp>
#include <vector>

#include "dense_reference.hpp"

namespace solar::learn::test {
namespace {

namespace ch = solar::channels;
using Q = num::q16_16;

constexpr int kPix = 4, kPixCh = 10, kM = kPix * kPixCh, kK = 7;
template <class S>
struct Rig {
    using Learner = QHebb<kM, kK, S>;
    using In = SparseInput<S, kM, 3 * kPix>;
    using Out = SparseOutput<S, kK>;
    ch::Encoder<ch::Cos2Basis, ch::LinearLayout<S, kPixCh>> pix{{S{0}, S{1}}};
    ch::Encoder<ch::Cos2Basis, ch::LinearLayout<S, kK>> out{{S{-1}, S{1}}};
    In features(const std::array<double, kPix>& x) const {
        In in;
        for (int p = 0; p < kPix; ++p)
            in.add(pix.encode(S{x[static_cast<std::size_t>(p)]}), p * kPixCh);
        return in;
    }
    Out target(double y) const { return output_from<S, kK>(out.encode(S{y})); }
};

DenseQHebb::Sparse as_pairs(const auto& s) {
    DenseQHebb::Sparse out;
    for (int i = 0; i < s.count; ++i)
        out.emplace_back(s.index[static_cast<std::size_t>(i)],
                         static_cast<double>(s.value[static_cast<std::size_t>(i)]));
    return out;
}

Params fixed_params(double q) {
    Params p;
    p.q = q;
    p.gamma = 0.05;
    // The scale folds back while the roots stay below 3.9 (fits_fixed): (1/s)^(1/q) < 3.9.
    p.renormalise_below = q == 1 ? 0.3 : (q == 2 ? 0.1 : 1.0 / 128);
    return p;
}

// The same random sparse lessons for the fixed learner and the dense reference: inputs in a
// small region so some columns are refreshed often, others rarely.
void teach_both(const Rig<Q>& fx, Rig<Q>::Learner& learner, DenseQHebb& ref, int lessons,
                unsigned seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0), out(-1.0, 1.0);
    for (int n = 0; n < lessons; ++n) {
        std::array<double, kPix> x{};
        for (double& xi : x) xi = unit(rng) * (n % 3 == 0 ? 1.0 : 0.3);
        const auto v = fx.features(x);
        const auto u = fx.target(out(rng));
        ASSERT_EQ(learner.update(v, u), Result::kOk);
        ref.update(as_pairs(v), as_pairs(u));
    }
}

class FixedEquivalence : public ::testing::TestWithParam<double> {};

// The linkage after 10,000 lessons: within 0.1 % of its largest element of the dense reference
// (0.6 % for q = 8, whose r^8 is formed from r^4 truncated to 2^-28); each update rounds the
// touched roots to 2^-14 of the lazily scaled value. Measured: 0.01-0.03 % (q 1, 2, 4), 0.36 % (8).
TEST_P(FixedEquivalence, TheFixedLearnerFollowsTheDenseReference) {
    const double q = GetParam();
    const Params p = fixed_params(q);
    Rig<Q> fx;
    auto learner = std::make_unique<Rig<Q>::Learner>();
    ASSERT_TRUE(learner->reset(p));
    DenseQHebb ref(kK, kM, q, p.gamma);
    teach_both(fx, *learner, ref, 10000, 42u);
    EXPECT_GE(learner->renormalisations(), 5u);
    const double cmax = ref.c.cwiseAbs().maxCoeff();
    double worst = 0;
    for (int k = 0; k < kK; ++k)
        for (int j = 0; j < kM; ++j)
            worst = std::max(worst,
                             std::abs(static_cast<double>(learner->linkage(k, j)) - ref.c(k, j)));
    std::printf("q %g: worst |C - C_ref| = %.2e of max %.3f (%.2f %%)\n", q, worst, cmax,
                100 * worst / cmax);
    EXPECT_LT(worst, (q == 8 ? 0.006 : 0.001) * cmax);
}
INSTANTIATE_TEST_SUITE_P(Q, FixedEquivalence, ::testing::Values(1.0, 2.0, 4.0, 8.0));

// At the drive's slow rates (γ 0.002 for the steering, 0.0005 for the throttle) a lesson moves a
// root by a few units of 2^-14 at most: the lessons must still add up as in double.
class FixedSlowRates : public ::testing::TestWithParam<double> {};
TEST_P(FixedSlowRates, TheFixedLearnerFollowsTheDenseReference) {
    const double gamma = GetParam();
    Params p = fixed_params(4);
    p.gamma = gamma;
    Rig<Q> fx;
    auto learner = std::make_unique<Rig<Q>::Learner>();
    ASSERT_TRUE(learner->reset(p));
    DenseQHebb ref(kK, kM, 4, gamma);
    teach_both(fx, *learner, ref, 20000, 43u);
    const double cmax = ref.c.cwiseAbs().maxCoeff();
    double worst = 0, sum_ref = 0, sum_fixed = 0;
    for (int k = 0; k < kK; ++k)
        for (int j = 0; j < kM; ++j) {
            const double c = static_cast<double>(learner->linkage(k, j));
            worst = std::max(worst, std::abs(c - ref.c(k, j)));
            sum_ref += ref.c(k, j), sum_fixed += c;
        }
    std::printf(
        "gamma %g: %llu renormalisations; worst |C - C_ref| = %.2e of max %.3f (%.2f %%); "
        "sum of C %.4f against %.4f\n",
        gamma, static_cast<unsigned long long>(learner->renormalisations()), worst, cmax,
        100 * worst / cmax, sum_fixed, sum_ref);
    EXPECT_GE(learner->renormalisations(), 1u);
    EXPECT_LT(worst, 0.005 * cmax);                    // measured 0.08 % and 0.21 %
    EXPECT_NEAR(sum_fixed, sum_ref, 0.002 * sum_ref);  // measured 0.02 % and 0.06 %
}
INSTANTIATE_TEST_SUITE_P(Gamma, FixedSlowRates, ::testing::Values(0.002, 0.0005));

// What the car reads: the strongest mode, its coherence and the match, with KL weighting
// cubed (the drive's configuration), on the same lessons in fixed and in double.
TEST(FixedQHebb, PredictionsDecodeToTheSameModesAsDouble) {
    Params p = fixed_params(4);
    p.gamma = 0.01;
    p.weighting = Weighting::kDivergence;
    p.divergence_power = 3;
    Rig<Q> fx;
    Rig<double> db;
    auto lf = std::make_unique<Rig<Q>::Learner>();
    auto ld = std::make_unique<Rig<double>::Learner>();
    ASSERT_TRUE(lf->reset(p));
    ASSERT_TRUE(ld->reset(p));
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> unit(0.0, 1.0), noise(-0.05, 0.05);
    // Steering from what it sees, and two-way where pixel 3 is bright (a fork).
    const auto lesson = [&](std::array<double, kPix>& x, double& y) {
        for (double& xi : x) xi = static_cast<double>(Q{unit(rng)});
        y = std::clamp(x[0] - x[1] + noise(rng), -1.0, 1.0);
        if (x[3] > 0.7) y = unit(rng) < 0.5 ? -0.6 : 0.6;
    };
    for (int n = 0; n < 4000; ++n) {
        std::array<double, kPix> x{};
        double y = 0;
        lesson(x, y);
        y = static_cast<double>(Q{y});
        ASSERT_EQ(lf->update(fx.features(x), fx.target(y)), Result::kOk);
        ASSERT_EQ(ld->update(db.features(x), db.target(y)), Result::kOk);
    }
    int agree = 0, n_probe = 0;
    double worst_diff = 0, worst_match = 0, worst_coherence = 0;
    const double spacing = 2.0 / (kK - 2);
    for (int n = 0; n < 2000; ++n) {
        std::array<double, kPix> x{};
        double y = 0;
        lesson(x, y);
        Rig<Q>::Learner::Output uf;
        Rig<double>::Learner::Output ud;
        ASSERT_TRUE(lf->predict(fx.features(x), uf));
        ASSERT_TRUE(ld->predict(db.features(x), ud));
        const auto mf = ch::decode_local<2>(fx.out.layout(), uf);
        const auto md = ch::decode_local<2>(db.out.layout(), ud);
        ASSERT_GT(md.count, 0);
        ASSERT_GT(mf.count, 0);
        ++n_probe;
        // A near tie between two modes may fall either way: compare the mode that decodes
        // nearest to double's strongest.
        if (std::abs(static_cast<double>(mf[0].value) - md[0].value) < 0.5 * spacing) {
            ++agree;
            // A mode half-way between channels decodes in two windows of nearly equal
            // evidence, with different coherence: either is right (the fork's ±0.6 sit there).
            const double frac = md[0].position - std::floor(md[0].position);
            if (std::abs(frac - 0.5) > 0.02)
                worst_coherence =
                    std::max(worst_coherence,
                             std::abs(static_cast<double>(mf[0].coherence) - md[0].coherence));
        }
        double best = 1e9;
        for (const auto& m : mf)
            best = std::min(best, std::abs(static_cast<double>(m.value) - md[0].value));
        worst_diff = std::max(worst_diff, best / spacing);
        if (best / spacing > 0.1 && std::getenv("SOLAR_DEBUG")) {
            std::printf("x %.3f %.3f %.3f %.3f | double:", x[0], x[1], x[2], x[3]);
            for (const auto& m : md)
                std::printf(" %.4f (%.4f, %.3f)", m.value, m.evidence, m.coherence);
            std::printf(" | fixed:");
            for (const auto& m : mf)
                std::printf(" %.4f (%.4f, %.3f)", static_cast<double>(m.value),
                            static_cast<double>(m.evidence), static_cast<double>(m.coherence));
            std::printf("\n");
        }
        const double match_f = static_cast<double>(
            lf->match(fx.features(x), fx.target(static_cast<double>(mf[0].value))));
        const double match_d =
            ld->match(db.features(x), db.target(static_cast<double>(mf[0].value)));
        worst_match = std::max(worst_match, std::abs(match_f - match_d));
    }
    std::printf(
        "strongest mode agrees %d of %d; worst distance to double's %.4f spacings; "
        "worst match difference %.2e; worst coherence difference %.2e\n",
        agree, n_probe, worst_diff, worst_match, worst_coherence);
    EXPECT_GE(agree, n_probe * 995 / 1000);  // the 0.995 (measured 1,994 of 2,000)
    EXPECT_LT(worst_diff, 0.05);             // measured 0.01
    EXPECT_LT(worst_coherence, 1e-3);        // block floating point keeps the coherence
    EXPECT_LT(worst_match, 5e-4);            // measured 4e-5
}

TEST(FixedQHebb, TheLinkageTakesTwoBytesAnElementAFloatLearnerEight) {
    using FixedLearner = QHebb<kM, kK, Q>;
    using FloatLearner = QHebb<kM, kK, float>;
    auto f = std::make_unique<FixedLearner>();
    EXPECT_EQ(sizeof(f->raw()), static_cast<std::size_t>(kM * kK) * 2);
    EXPECT_EQ(FixedLearner::kLinkageBytes, static_cast<std::size_t>(kM * kK) * 2);
    // Float keeps D and its root (4 bytes each): the fixed learner holds a quarter of that.
    EXPECT_EQ(FloatLearner::kLinkageBytes, static_cast<std::size_t>(kM * kK) * 8);
}

TEST(FixedQHebb, ParametersItCannotHoldAreRefused) {
    auto f = std::make_unique<QHebb<kM, kK, Q>>();
    Params p = fixed_params(4);
    EXPECT_TRUE(f->reset(p));
    p.q = 3;  // no exact power chain
    EXPECT_FALSE(f->reset(p));
    p = fixed_params(4);
    p.renormalise_below = 1e-12;  // the float default: 1/s would leave q16_16
    EXPECT_FALSE(f->reset(p));
    p = fixed_params(1);
    p.renormalise_below = 0.1;  // q 1: the roots would reach 10
    EXPECT_FALSE(f->reset(p));
    EXPECT_TRUE(f->reset(QHebb<kM, kK, Q>::default_params()));
}

TEST(FixedQHebb, NegativeInputsAreRefusedAndNeverReachTheLinkage) {
    Rig<Q> fx;
    auto f = std::make_unique<Rig<Q>::Learner>();
    ASSERT_TRUE(f->reset(fixed_params(4)));
    Rig<Q>::In v;
    v.push(3, Q{-0.5});
    EXPECT_FALSE(v.valid);
    EXPECT_EQ(f->update(v, fx.target(0.2)), Result::kRejectedInput);
    EXPECT_EQ(f->rejected(), 1u);
    for (const auto r : f->raw()) ASSERT_EQ(r, num::uq2_14{});
}

// A fixed model file holds the roots (2 bytes each) and names its scalar; it round-trips bit for
// bit; a float model is refused by a fixed learner with its own error, and the reverse.
TEST(FixedQHebb, ModelFilesRecordTheScalarAndRefuseTheOtherOne) {
    using FixedLearner = Rig<Q>::Learner;
    using FloatLearner = QHebb<kM, kK, float>;
    Rig<Q> fx;
    auto a = std::make_unique<FixedLearner>();
    Params p = fixed_params(4);
    p.weighting = Weighting::kDivergence;
    ASSERT_TRUE(a->reset(p));
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    for (int n = 0; n < 500; ++n)
        a->update(fx.features({unit(rng), unit(rng), unit(rng), unit(rng)}),
                  fx.target(2 * unit(rng) - 1));
    std::vector<std::byte> file(model_bytes<kM, kK, Q>());
    EXPECT_EQ(file.size(), kModelHeaderBytes + kM * kK * 2 + 4);
    ASSERT_EQ(save_model(*a, file), file.size());
    const ModelInfo info = inspect_model(file);
    EXPECT_EQ(info.status, LoadError::kOk);
    EXPECT_EQ(info.scalar, ScalarFormat::kFixedQ16_16);
    EXPECT_EQ(to_string(info.scalar), "fixed q16_16 (uq2_14 linkage)");
    EXPECT_NEAR(model_linkage(info, file, 2, 5), static_cast<double>(a->linkage(2, 5)), 1e-4);

    auto b = std::make_unique<FixedLearner>();
    auto scratch = std::make_unique<ModelScratch<kM, kK, Q>>();
    ASSERT_EQ(load_model(*b, file, *scratch), LoadError::kOk);
    EXPECT_TRUE(std::equal(a->raw().begin(), a->raw().end(), b->raw().begin()));
    EXPECT_EQ(a->scale(), b->scale());
    const auto v = fx.features({0.2, 0.4, 0.6, 0.8});
    FixedLearner::Output ua, ub;
    ASSERT_TRUE(a->predict(v, ua));
    ASSERT_TRUE(b->predict(v, ub));
    EXPECT_EQ(ua, ub);  // the same state, the same integers

    auto as_float = std::make_unique<FloatLearner>();
    auto float_scratch = std::make_unique<ModelScratch<kM, kK, float>>();
    EXPECT_EQ(load_model(*as_float, file, *float_scratch), LoadError::kScalarMismatch);
    std::vector<std::byte> float_file(model_bytes<kM, kK, float>());
    ASSERT_EQ(save_model(*as_float, float_file), float_file.size());
    const auto before = std::vector<Rig<Q>::Learner::Stored>(b->raw().begin(), b->raw().end());
    EXPECT_EQ(load_model(*b, float_file, *scratch), LoadError::kScalarMismatch);
    EXPECT_TRUE(std::equal(before.begin(), before.end(), b->raw().begin()));  // untouched
    EXPECT_EQ(to_string(LoadError::kScalarMismatch), "scalar_mismatch");

    // A scale that is no q31_32 value cannot come from a fixed learner.
    auto odd = file;
    const double bad_scale = 0.5 + 1e-9;
    std::memcpy(odd.data() + 120, &bad_scale, 8);
    const std::uint32_t crc = crc32(std::span<const std::byte>(odd.data(), odd.size() - 4));
    std::memcpy(odd.data() + odd.size() - 4, &crc, 4);
    EXPECT_EQ(inspect_model(odd).status, LoadError::kBadValues);
}

}  // namespace
}  // namespace solar::learn::test
