// The drive built with the fixed-point learner (this binary is compiled with SOLAR_FIXED_LEARNER,
// as solar-drive-fixed is): a float car's model file is refused as another scalar's and kept
// aside, the car learns from empty, saves a model of its own and loads it at the next boot.
// (test_drive_alloc_fixed counts its heap allocations: test_drive_alloc.cpp in this build.)
#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "drive_fixture.hpp"

namespace solar::drive::test {
namespace {

static_assert(config::kFixedLearner, "built with SOLAR_FIXED_LEARNER");

using FloatSteer = learn::QHebb<config::kInputs, config::kSteerChannels, float>;
using FloatThrottle = learn::QHebb<config::kInputs, config::kThrottleChannels, float>;
FloatSteer g_float_steer;  // a float car's learners (static storage: they are large)
FloatThrottle g_float_throttle;

std::vector<char> read_all(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(FixedDrive, AFloatCarsModelIsRefusedAsAnotherScalarsAndTheCarLearnsItsOwn) {
    const std::string dir = temp_dir("fixedmodel");
    // A float car's model file: the pair header, its float steering and throttle models, and
    // its regressions and familiarity (left zero here: the size is refused first). It is twice
    // this build's whole model buffer.
    ASSERT_TRUE(g_float_steer.reset(config::learner_params()));
    ASSERT_TRUE(g_float_throttle.reset(config::throttle_params()));
    const std::vector<std::byte> file = write_pair_file(dir, g_float_steer, g_float_throttle);
    ASSERT_GT(file.size(), Brain::kBufferBytes);

    std::uint64_t samples = 0;
    {
        Car car("loop", 1e9, 120, {}, dir);
        EXPECT_EQ(car.boot.steer.state, ModelState::kRefused);
        EXPECT_EQ(car.boot.steer.error, learn::LoadError::kScalarMismatch);
        EXPECT_EQ(car.boot.steer.kept_name(), "drive.model.rejected-1");
        EXPECT_TRUE(car.boot.may_save);
        EXPECT_EQ(brain().steer.samples(), 0u);
        car.run_until(5);
        samples = brain().steer.samples();
        EXPECT_GT(samples, 100u);  // 5 s of teaching at 30 frames a second
        car.dev->can.inject(can::pack(can::Command{can::ArmRequest::kDisarm}));
        EXPECT_TRUE(car.step().saved);
    }
    // The float file is kept as it was; the fixed car's own model loads at the next boot.
    const std::vector<char> kept = read_all(dir + "/drive.model.rejected-1");
    ASSERT_EQ(kept.size(), file.size());
    EXPECT_EQ(std::memcmp(kept.data(), file.data(), file.size()), 0);
    EXPECT_LE(std::filesystem::file_size(dir + "/drive.model"), Brain::kBufferBytes);
    Car again("loop", 1e9, 120, {}, dir);
    EXPECT_EQ(again.boot.steer.state, ModelState::kLoaded);
    EXPECT_EQ(again.boot.throttle.state, ModelState::kLoaded);
    EXPECT_EQ(brain().steer.samples(), samples);
}

}  // namespace
}  // namespace solar::drive::test
