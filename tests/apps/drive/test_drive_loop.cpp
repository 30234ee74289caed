// The drive loop on the simulated car: modes from the RC switch, lessons, failsafe reaction
// times, override, CAN input checking, telemetry, and model persistence with quarantine.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "drive_fixture.hpp"

namespace solar::drive::test {
namespace {

constexpr hal::StampNs kMs = hal::kNsPerMs;

TEST(DriveLoop, BootsDisarmedThenTeachesFromTheSwitch) {
    Car car("loop");
    EXPECT_EQ(car.boot.steer.state, ModelState::kAbsent);
    const StepRecord first = car.step();
    EXPECT_EQ(first.mode, Mode::kDisarmed);
    EXPECT_EQ(first.out_steer, 0.f);
    EXPECT_EQ(first.out_throttle, 0.f);
    car.run_until(5);
    EXPECT_EQ(car.last.mode, Mode::kTeach);
    EXPECT_GT(car.loop->counters().lessons, 100u);  // every frame with throttle trains
    EXPECT_GT(brain().steer.samples(), 100u);
    // Telemetry goes out every step and says what the loop did.
    ASSERT_EQ(car.loop->can_sent().size(), 2u);
    const can::Telemetry t = can::unpack_telemetry(car.loop->can_sent()[0]);
    EXPECT_EQ(t.mode, static_cast<std::uint8_t>(Mode::kTeach));
    EXPECT_TRUE(t.armed);
    EXPECT_NEAR(t.steer_rad, static_cast<double>(car.last.out_steer) * 0.4, 2e-4);
}

// Failsafe: neutral outputs within 100 ms of simulated time after the cause is detectable.
hal::StampNs time_to_failsafe(Car& car, hal::StampNs detectable_ns, FailsafeCause cause) {
    for (int i = 0; i < 100; ++i) {
        const StepRecord r = car.step();
        if (r.mode == Mode::kFailsafe) {
            EXPECT_EQ(r.cause, cause);
            EXPECT_EQ(r.out_steer, 0.f);
            EXPECT_EQ(r.out_throttle, 0.f);
            return r.stamp_ns - detectable_ns;
        }
    }
    return -1;
}

TEST(DriveLoop, StaleCameraFailsafeWithin100ms) {
    Car car("loop");
    car.run_until(3);
    ASSERT_EQ(car.last.mode, Mode::kTeach);
    const hal::StampNs last_frame = car.dev->sim.frame_stamp_ns();
    car.dev->sim.set_camera_stalled(true);
    // More than 3 frames missing: detectable once the 4th is overdue.
    const hal::StampNs detectable = last_frame + 4 * car.dev->sim.frame_period_ns();
    const hal::StampNs dt = time_to_failsafe(car, detectable, FailsafeCause::kStaleCamera);
    EXPECT_GE(dt, 0);
    EXPECT_LE(dt, 100 * kMs);
    // Frames back: still neutral until the person disarms and re-arms.
    car.dev->sim.set_camera_stalled(false);
    car.run_until(car.dev->sim.now_s() + 1);
    EXPECT_EQ(car.last.mode, Mode::kFailsafe);
    EXPECT_EQ(car.last.out_throttle, 0.f);
}

TEST(DriveLoop, LostRcFailsafeWithin100ms) {
    Car car("loop");
    car.run_until(3);
    const hal::StampNs at = car.dev->sim.now_ns();
    car.dev->sim.set_rc_lost(true);
    const hal::StampNs dt = time_to_failsafe(car, at, FailsafeCause::kRcLost);
    EXPECT_GE(dt, 0);
    EXPECT_LE(dt, 100 * kMs);
}

TEST(DriveLoop, MissingHeartbeatFailsafeWithin100ms) {
    SafetyConfig safety;
    safety.heartbeat_timeout_ns = 200 * kMs;
    Car car("loop", 1e9, 120, safety);
    std::uint8_t n = 0;
    while (car.dev->sim.now_s() < 3) {  // a heartbeat every 50 ms keeps it going
        hal::CanFrame hb = can::frame_for(can::kIdHeartbeat);
        hb.data[0] = n++;
        car.dev->can.inject(hb);
        car.step();
        ASSERT_NE(car.last.mode, Mode::kFailsafe);
    }
    ASSERT_EQ(car.last.mode, Mode::kTeach);
    const hal::StampNs detectable = car.dev->sim.now_ns() + 200 * kMs;
    const hal::StampNs dt = time_to_failsafe(car, detectable, FailsafeCause::kHeartbeatLost);
    EXPECT_GE(dt, 0);
    EXPECT_LE(dt, 100 * kMs);
}

TEST(DriveLoop, LoopOverrunFailsafeWithin100ms) {
    Car car("loop");
    car.run_until(3);
    car.dev->sim.set_step_cost_ns(80 * kMs);  // budget 50 ms
    const StepRecord slow = car.step();
    EXPECT_GE(slow.step_ns, 80 * kMs);
    car.dev->sim.set_step_cost_ns(0);
    const hal::StampNs detectable = slow.stamp_ns + slow.step_ns;
    const hal::StampNs dt = time_to_failsafe(car, detectable, FailsafeCause::kLoopOverrun);
    EXPECT_GE(dt, 0);
    EXPECT_LE(dt, 100 * kMs);
}

TEST(DriveLoop, OverrideTakesOverOnTheSameStepAndIsALesson) {
    // Barely taught: the safety driver has to step in soon after the hand-over.
    Car car("loop", 3, 120);
    int takeovers = 0;
    Mode before = Mode::kDisarmed;
    while (car.dev->sim.now_s() < 60 && takeovers < 3) {
        const StepRecord r = car.step();
        const bool stick = std::abs(r.stick_steer) > 0.08f || std::abs(r.stick_throttle) > 0.08f;
        if ((before == Mode::kAutoFull || before == Mode::kAutoSteer) && stick) {
            EXPECT_EQ(r.mode, Mode::kOverride) << "at " << r.stamp_ns;
            EXPECT_TRUE(r.lesson);
            ++takeovers;
        }
        before = r.mode;
    }
    EXPECT_GE(takeovers, 1);
}

TEST(DriveLoop, BadCanInputIsCountedAndIgnored) {
    Car car("loop");
    car.run_until(1);
    ASSERT_EQ(car.last.mode, Mode::kTeach);
    hal::CanFrame unknown;
    unknown.id = 0x123;
    unknown.dlc = 8;
    hal::CanFrame short_disarm = can::pack(can::Command{can::ArmRequest::kDisarm});
    short_disarm.dlc = 2;
    can::Command bad_mode;
    bad_mode.counter = 0;
    hal::CanFrame bad_enum = can::pack(bad_mode);
    bad_enum.data[0] = 0x1C;  // MODE_REQUEST = 7: undefined
    car.dev->can.inject(unknown);
    car.dev->can.inject(short_disarm);
    car.dev->can.inject(bad_enum);
    car.step();
    const can::RxCounters& c = car.loop->can_counters();
    EXPECT_EQ(c.unknown_id, 1u);
    EXPECT_EQ(c.bad_length, 1u);
    EXPECT_EQ(c.bad_value, 1u);
    EXPECT_EQ(car.last.mode, Mode::kTeach);  // the malformed disarm did nothing
    const can::Status st = [&] {
        for (const hal::CanFrame& f : car.loop->can_sent())
            if (f.id == can::kIdStatus)
                return can::Status{0, 0, 0, can::get(f, can::kStatusSignals[3])};
        return can::Status{};
    }();
    EXPECT_EQ(st.can_dropped, 3.0);
    // A well-formed disarm is obeyed.
    car.dev->can.inject(can::pack(can::Command{can::ArmRequest::kDisarm}));
    car.step();
    EXPECT_EQ(car.last.mode, Mode::kDisarmed);
    EXPECT_EQ(car.last.out_throttle, 0.f);
}

TEST(DriveLoop, RoutePriorFromCanIsUsed) {
    Car car("loop");
    car.run_until(1);
    can::Command c;
    c.route = can::RoutePrior::kLeft;
    c.speed_limit_mps = 0.5;
    car.dev->can.inject(can::pack(c));
    car.step();
    EXPECT_EQ(car.last.route, can::RoutePrior::kLeft);
}

TEST(DriveLoop, ModelIsSavedOnDisarmAndLoadedAtBoot) {
    const std::string dir = temp_dir("persist");
    {
        Car car("loop", 1e9, 120, {}, dir);
        car.run_until(10);
        ASSERT_GT(car.loop->counters().lessons, 200u);
        car.dev->can.inject(can::pack(can::Command{can::ArmRequest::kDisarm}));
        const StepRecord r = car.step();
        EXPECT_EQ(r.mode, Mode::kDisarmed);
        EXPECT_TRUE(r.saved);
    }
    const std::uint64_t samples = brain().steer.samples();
    Car again("loop", 1e9, 120, {}, dir);
    EXPECT_EQ(again.boot.steer.state, ModelState::kLoaded);
    EXPECT_EQ(again.boot.throttle.state, ModelState::kLoaded);
    EXPECT_EQ(brain().steer.samples(), samples);
}

TEST(DriveLoop, CorruptModelIsKeptAsideAndTheCarStartsEmpty) {
    const std::string dir = temp_dir("corrupt");
    {
        std::ofstream(dir + "/steer.sqhb") << "not a model at all";
        std::ofstream(dir + "/steer.sqhb.rejected-1") << "an older refused file";
    }
    Car car("loop", 1e9, 120, {}, dir);
    EXPECT_EQ(car.boot.steer.state, ModelState::kRefused);
    EXPECT_EQ(car.boot.steer.error, learn::LoadError::kBadMagic);
    EXPECT_EQ(car.boot.steer.kept_name(), "steer.sqhb.rejected-2");
    EXPECT_FALSE(std::filesystem::exists(dir + "/steer.sqhb"));
    std::ifstream older(dir + "/steer.sqhb.rejected-1"), kept(dir + "/steer.sqhb.rejected-2");
    std::string a, b;
    std::getline(older, a), std::getline(kept, b);
    EXPECT_EQ(a, "an older refused file");  // never overwritten
    EXPECT_EQ(b, "not a model at all");
    EXPECT_EQ(brain().steer.samples(), 0u);
    // And it drives on: teaching fills the empty model.
    car.run_until(3);
    EXPECT_GT(brain().steer.samples(), 0u);
}

}  // namespace
}  // namespace solar::drive::test
