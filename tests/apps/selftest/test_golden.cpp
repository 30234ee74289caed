// The learner's golden vectors: the committed ones are what the double reference makes, this
// build's float learner agrees within the documented tolerance (on the host and, cross-built,
// under qemu-aarch64), and a different learner does not. The fixed learner's are met bit for
// bit (the same integers on every CPU).
#include <gtest/gtest.h>

#include <cstdlib>

#include "golden.hpp"
#include "golden_fixed_vectors.hpp"
#include "golden_vectors.hpp"

namespace solar::selftest {
namespace {

TEST(Golden, TheCommittedVectorsAreWhatTheDoubleReferenceMakes) {
    const GoldenResult ref = golden_run<double>();
    if (const char* path = std::getenv("SOLAR_WRITE_GOLDEN")) {
        ASSERT_TRUE(write_golden_header(ref, path));
        GTEST_SKIP() << "written to " << path << "; rebuild and run again";
    }
    // %.17g round-trips a double: the same numbers, up to how this CPU's libm rounds.
    EXPECT_LT(golden_distance(ref, kGoldenReference), 1e-6);
    EXPECT_EQ(ref.samples, static_cast<std::uint64_t>(kGoldenLessons));
}

TEST(Golden, TheCarsFloatLearnerAgreesWithinTheTolerance) {
    const double d = golden_distance(golden_run<float>(), kGoldenReference);
    RecordProperty("distance_in_tolerances", std::to_string(d));
    EXPECT_LE(d, 1.0);
}

TEST(Golden, ALearnerThatDiffersIsCaught) {
    GoldenResult r = golden_run<double>();
    r.predict[3] += 1e-2;  // a prediction off by a hundredth of a channel
    EXPECT_GT(golden_distance(r, kGoldenReference), 1.0);
    r = golden_run<double>();
    r.encode_first[0] += 1;
    EXPECT_GT(golden_distance(r, kGoldenReference), 1.0);
}

TEST(Golden, TheFixedLearnerMeetsItsVectorsBitForBit) {
    const GoldenResult got = golden_run<num::q16_16>();
    if (const char* path = std::getenv("SOLAR_WRITE_GOLDEN_FIXED")) {
        ASSERT_TRUE(write_golden_header(got, path, "kGoldenFixedReference",
                                        "the fixed learner (golden_run<num::q16_16>)",
                                        "SOLAR_WRITE_GOLDEN_FIXED"));
        GTEST_SKIP() << "written to " << path << "; rebuild and run again";
    }
    EXPECT_EQ(golden_mismatches(got, kGoldenFixedReference), 0);
    EXPECT_EQ(got.samples, static_cast<std::uint64_t>(kGoldenLessons));
    // The same problem as the double reference's: codes and decoded values agree to the
    // tables' and 2^-16's bounds (its predictions are block floating point, not comparable).
    GoldenResult near = got;
    near.predict = kGoldenReference.predict;
    near.linkage_sum = kGoldenReference.linkage_sum;
    EXPECT_LE(golden_distance(near, kGoldenReference), 1.0);
    // One unit in the last place anywhere is a mismatch.
    GoldenResult off = got;
    off.predict[5] += 1.0 / 65536;
    EXPECT_EQ(golden_mismatches(off, kGoldenFixedReference), 1);
}

}  // namespace
}  // namespace solar::selftest
