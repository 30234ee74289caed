// Familiarity: the self-assessment's thresholds follow the taught views' own match and
// coherence (quantiles of decaying histograms), fall back to the absolute ones before enough
// lessons, forget an old road, and survive a save and load bit for bit.
#include <gtest/gtest.h>

#include <array>
#include <cstddef>
#include <cstring>
#include <limits>
#include <random>
#include <solar/learn/learn.hpp>
#include <span>

namespace solar::learn::test {
namespace {

using Fam = Familiarity<float>;
constexpr float kMatchLow = 0.9f, kCoherenceLow = 0.01f;
using File = std::array<std::byte, familiarity_bytes<float>()>;

// n lessons with the match uniform in [lo, hi] and the coherence uniform in [clo, chi].
void teach(Fam& f, int n, float lo, float hi, float clo, float chi, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> m(lo, hi), c(clo, chi);
    for (int i = 0; i < n; ++i) f.add(m(rng), c(rng));
}

void expect_absolute(const Fam::Thresholds& t) {
    EXPECT_EQ(t.match_flag, kMatchLow);
    EXPECT_EQ(t.match_lost, kMatchLow);
    EXPECT_EQ(t.coherence_flag, kCoherenceLow);
}

// The flag threshold for a reference mismatch `ref` (the true quantile), within a bin.
void expect_flag_for(const Fam& f, double ref) {
    const double mis = 1.0 - static_cast<double>(f.thresholds(kMatchLow, kCoherenceLow).match_flag);
    EXPECT_GE(mis, f.params().flag_factor * ref * 0.99);
    EXPECT_LE(mis, f.params().flag_factor * ref * 1.19 * 1.01);
}

TEST(Familiarity, UntaughtItUsesTheAbsoluteThresholds) {
    Fam f;
    teach(f, 299, 0.80f, 0.85f, 0.001f, 0.003f, 1);  // relative ones would be far lower
    const auto t = f.thresholds(kMatchLow, kCoherenceLow);
    EXPECT_FALSE(t.relative);
    expect_absolute(t);
}

TEST(Familiarity, TheThresholdsAreQuantilesOfTheTaughtViews) {
    // Taught views match 0.90-0.98: 5 % of them are below 0.904 (mismatch above 0.096).
    Fam f;
    teach(f, 3000, 0.90f, 0.98f, 0.002f, 0.2f, 2);
    const auto t = f.thresholds(kMatchLow, kCoherenceLow);
    ASSERT_TRUE(t.relative);
    const FamiliarityParams& p = f.params();
    // Quarter-octave bins: the reference lies within one bin (x 1.19) above the true quantile.
    expect_flag_for(f, 0.096);  // the 95th percentile of the mismatch
    const double mis_flag = 1.0 - static_cast<double>(t.match_flag);
    EXPECT_NEAR((1.0 - static_cast<double>(t.match_lost)) / mis_flag, p.lost_factor / p.flag_factor,
                1e-5);
    EXPECT_LT(t.match_lost, kMatchLow);
    // The match_low of 0.9 would have flagged a tenth of this road's ordinary frames.
    EXPECT_LT(t.match_flag, kMatchLow);
    // Coherence: 5 % below 0.0119; the flag below that / flag_factor, within a bin.
    EXPECT_LE(t.coherence_flag, 0.0119 / p.flag_factor * 1.01);
    EXPECT_GE(t.coherence_flag, 0.0119 / p.flag_factor / 1.19 * 0.99);
}

TEST(Familiarity, TheCoherenceMayHaveAFactorOfItsOwnWhichAFileDoesNotKeep) {
    // The same views as above: with coherence_factor 3 the coherence is flagged below a third
    // of its reference, the match as before; a file saved with the default factor loads into a
    // learner with factor 3 and is read with 3. Factors below 1 or above 64 are invalid (0
    // means flag_factor).
    FamiliarityParams p3;
    p3.coherence_factor = 3;
    ASSERT_TRUE(p3.valid());
    Fam f, g(p3);
    teach(f, 3000, 0.90f, 0.98f, 0.002f, 0.2f, 2);
    teach(g, 3000, 0.90f, 0.98f, 0.002f, 0.2f, 2);
    const auto a = f.thresholds(kMatchLow, kCoherenceLow),
               b = g.thresholds(kMatchLow, kCoherenceLow);
    EXPECT_EQ(a.match_flag, b.match_flag);
    EXPECT_EQ(a.match_lost, b.match_lost);
    EXPECT_NEAR(static_cast<double>(b.coherence_flag),
                static_cast<double>(a.coherence_flag) * p3.flag_factor / 3, 1e-7);
    File buf{};
    ASSERT_EQ(save_familiarity(f, buf), buf.size());
    Fam h(p3);
    ASSERT_EQ(load_familiarity(h, buf), LoadError::kOk);
    EXPECT_EQ(h.thresholds(kMatchLow, kCoherenceLow).coherence_flag, b.coherence_flag);
    for (const double bad : {0.5, 65.0, -1.0}) {
        FamiliarityParams q;
        q.coherence_factor = bad;
        EXPECT_FALSE(q.valid()) << bad;
    }
}

TEST(Familiarity, AFewOddFramesDoNotMoveIt) {
    Fam f;
    teach(f, 3000, 0.85f, 0.95f, 0.002f, 0.3f, 3);
    const auto before = f.thresholds(kMatchLow, kCoherenceLow);
    ASSERT_LT(before.match_flag, kMatchLow);  // relative, not capped
    ASSERT_LT(before.coherence_flag, kCoherenceLow);
    teach(f, 5, 0.5f, 0.6f, 0.0001f, 0.001f, 4);  // 5 frames of something else entirely
    const auto after = f.thresholds(kMatchLow, kCoherenceLow);
    // At most one quarter-octave bin (a 1 % quantile would follow them down to 0.6 / 0.001).
    const double mis_ratio = (1.0 - static_cast<double>(after.match_flag)) /
                             (1.0 - static_cast<double>(before.match_flag));
    EXPECT_LE(mis_ratio, 1.19 * 1.001);
    EXPECT_GE(static_cast<double>(after.coherence_flag),
              static_cast<double>(before.coherence_flag) / 1.19 * 0.999);
}

TEST(Familiarity, AWellKnownRoadIsJudgedNoStricterThanTheAbsoluteThresholds) {
    // Taught views match 0.985-0.999: relative thresholds would be stricter than match_low;
    // the absolute ones stand (a road whose views match worse lowers the bars, none raises them).
    Fam f;
    teach(f, 3000, 0.985f, 0.999f, 0.1f, 0.3f, 11);
    const auto t = f.thresholds(kMatchLow, kCoherenceLow);
    ASSERT_TRUE(t.relative);
    expect_absolute(t);
}

TEST(Familiarity, NothingTaughtOrLoadedMakesACarThatNeverAsksOrStops) {
    // Views that never matched (a poor model, or a file of such histograms): the thresholds
    // stop at the floors, so the car still asks and still fails safe.
    Fam f;
    teach(f, 3000, 0.0f, 0.05f, 0.0f, 0.0001f, 12);
    const auto t = f.thresholds(kMatchLow, kCoherenceLow);
    ASSERT_TRUE(t.relative);
    EXPECT_EQ(t.match_flag, static_cast<float>(f.params().flag_floor));
    EXPECT_EQ(t.match_lost, static_cast<float>(f.params().lost_floor));
    EXPECT_EQ(t.coherence_flag, static_cast<float>(f.params().coherence_floor));
    File file{};
    ASSERT_EQ(save_familiarity(f, file), file.size());
    Fam g;
    ASSERT_EQ(load_familiarity(g, file), LoadError::kOk);
    EXPECT_EQ(g.thresholds(kMatchLow, kCoherenceLow).match_lost,
              static_cast<float>(g.params().lost_floor));
}

TEST(Familiarity, ANewRoadReplacesTheOld) {
    Fam f;
    teach(f, 3000, 0.85f, 0.95f, 0.1f, 0.3f, 6);
    expect_flag_for(f, 0.145);                    // 5 % of the mismatches above 0.145
    teach(f, 6000, 0.93f, 0.97f, 0.1f, 0.3f, 7);  // ~6 x the memory of 1 / forget
    expect_flag_for(f, 0.068);
}

TEST(Familiarity, NotANumberIsNoLesson) {
    Fam f;
    f.add(std::numeric_limits<float>::quiet_NaN(), 0.1f);
    f.add(0.9f, std::numeric_limits<float>::infinity());
    EXPECT_EQ(f.lessons(), 0u);
}

// A learner's familiarity taught on a road that matches 0.92-0.99, and its file.
File taught_file(Fam& f, std::uint64_t seed) {
    teach(f, 2500, 0.92f, 0.99f, 0.01f, 0.3f, seed);
    File buf{};
    EXPECT_EQ(save_familiarity(f, buf), buf.size());
    return buf;
}

TEST(FamiliarityFile, SavedAndLoadedItJudgesAlike) {
    Fam f;
    const File buf = taught_file(f, 8);
    ASSERT_TRUE(f.thresholds(kMatchLow, kCoherenceLow).relative);
    Fam g;
    ASSERT_EQ(load_familiarity(g, buf), LoadError::kOk);
    EXPECT_EQ(g.lessons(), f.lessons());
    EXPECT_EQ(g.mismatch().bins(), f.mismatch().bins());
    EXPECT_EQ(g.coherence().bins(), f.coherence().bins());
    const auto a = f.thresholds(kMatchLow, kCoherenceLow),
               b = g.thresholds(kMatchLow, kCoherenceLow);
    EXPECT_EQ(a.match_flag, b.match_flag);
    EXPECT_EQ(a.match_lost, b.match_lost);
    EXPECT_EQ(a.coherence_flag, b.coherence_flag);
}

TEST(FamiliarityFile, ABadFileChangesNothing) {
    Fam f;
    const File buf = taught_file(f, 9);
    Fam g;
    teach(g, 400, 0.5f, 0.6f, 0.01f, 0.3f, 10);
    const auto before = g.mismatch().bins();
    auto corrupt = buf;
    corrupt[kFamiliarityHeaderBytes + 5] ^= std::byte{0x40};
    EXPECT_EQ(load_familiarity(g, corrupt), LoadError::kBadChecksum);
    EXPECT_EQ(load_familiarity(g, std::span<const std::byte>(buf).first(buf.size() - 1)),
              LoadError::kTruncated);
    FamiliarityParams other;
    other.share = 0.1;
    Fam h(other);
    teach(h, 400, 0.5f, 0.6f, 0.01f, 0.3f, 13);
    EXPECT_EQ(load_familiarity(h, buf), LoadError::kParamsDiffer);
    Familiarity<double> d;  // the same histograms in double: another scalar size
    std::array<std::byte, familiarity_bytes<double>()> wide{};
    ASSERT_EQ(save_familiarity(d, wide), wide.size());
    EXPECT_EQ(load_familiarity(g, std::span<const std::byte>(wide)), LoadError::kSizeMismatch);
    auto version = buf;
    version[4] = std::byte{9};
    EXPECT_EQ(load_familiarity(g, version), LoadError::kBadVersion);
    auto negative = buf;  // a negative mass, with a CRC that fits it
    const float minus = -1.f;
    std::memcpy(negative.data() + kFamiliarityHeaderBytes, &minus, sizeof minus);
    const std::uint32_t crc =
        crc32(std::span<const std::byte>(negative.data(), negative.size() - 4));
    std::memcpy(negative.data() + negative.size() - 4, &crc, 4);
    EXPECT_EQ(load_familiarity(g, negative), LoadError::kBadValues);
    EXPECT_EQ(g.mismatch().bins(), before);
    EXPECT_EQ(g.lessons(), 400u);
    EXPECT_EQ(h.lessons(), 400u);
}

}  // namespace
}  // namespace solar::learn::test
