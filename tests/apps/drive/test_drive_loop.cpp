// The drive loop on the simulated car: modes from the RC switch, lessons, failsafe reaction
// times, override, CAN input checking, telemetry, and model persistence with quarantine.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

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

// Teaches `seconds` on the loop, disarms over CAN (which saves) and returns the folder.
std::string taught_storage(const std::string& tag, double seconds) {
    const std::string dir = temp_dir(tag);
    Car car("loop", 1e9, 120, {}, dir);
    car.run_until(seconds);
    EXPECT_GT(car.loop->counters().lessons, 200u);
    car.dev->can.inject(can::pack(can::Command{can::ArmRequest::kDisarm}));
    EXPECT_TRUE(car.step().saved);
    return dir;
}

TEST(DriveLoop, AfterARebootItSteersByTheAssociationAlone) {
    // The association is saved, the local regressions are not: after a reboot the car must
    // steer by the association's own value, not be pulled to straight ahead by empty regressors.
    const std::string dir = taught_storage("reboot", 25);
    Car car("loop", 0.5, 120, {}, dir);
    ASSERT_EQ(car.boot.steer.state, ModelState::kLoaded);
    int autonomous = 0, turning = 0;
    while (car.dev->sim.now_s() < 8) {
        const StepRecord r = car.step();
        if (r.mode != Mode::kAutoFull || !r.predicted) continue;
        ++autonomous;
        // The few lessons of the 0.2 s between arming and auto may move it only a little.
        EXPECT_NEAR(r.pred_steer, r.pred_steer_assoc, 0.05f) << "at " << r.stamp_ns;
        turning += std::abs(r.pred_steer) > 0.05f ? 1 : 0;
    }
    EXPECT_GT(autonomous, 100);
    EXPECT_GT(turning, 10);  // it does steer into the bends
}

TEST(DriveLoop, TheRegressionsAdaptWhenTheRoadChangesAfterALongTeach) {
    // An hour of one answer (10^4 lessons of a channel), then the same view needs another: the
    // drive configuration's regressions must follow within 3,000 lessons (the association forgets
    // in ~500).
    Brain& b = brain();
    b.reset();
    const channels::Encoder<channels::Cos2Basis, config::SteerLayout> enc(
        config::SteerLayout(config::kSteerLo, config::kSteerHi));
    const auto u = learn::output_from<config::Scalar, config::kSteerChannels>(enc.encode(0.f));
    const int centre = enc.encode(0.f).first + 1;
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> texture(0.3f, 0.7f);
    auto view = [&] {
        config::Features::Thumb z;
        for (int i = 0; i + 1 < z.size(); ++i) z(i) = texture(rng);
        z(z.size() - 1) = 1.f;
        return z;
    };
    for (int n = 0; n < 10'000; ++n) ASSERT_TRUE(b.regression.train(view(), 0.2f, u));
    const config::Features::Thumb z = view();
    EXPECT_NEAR(b.regression.channel_value(centre, z), 0.2f, 0.02f);
    for (int n = 0; n < 3'000; ++n) ASSERT_TRUE(b.regression.train(view(), -0.2f, u));
    EXPECT_NEAR(b.regression.channel_value(centre, z), -0.2f, 0.03f);
}

TEST(DriveLoop, ACorruptThrottleModelIsKeptAsideToo) {
    const std::string dir = taught_storage("throttle-corrupt", 10);
    {
        std::fstream f(dir + "/throttle.sqhb", std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(200);
        f.put('\x55');
    }
    Car car("loop", 1e9, 120, {}, dir);
    EXPECT_EQ(car.boot.steer.state, ModelState::kLoaded);
    EXPECT_EQ(car.boot.throttle.state, ModelState::kRefused);
    EXPECT_EQ(car.boot.throttle.error, learn::LoadError::kBadChecksum);
    EXPECT_EQ(car.boot.throttle.kept_name(), "throttle.sqhb.rejected-1");
    EXPECT_TRUE(std::filesystem::exists(dir + "/throttle.sqhb.rejected-1"));
    EXPECT_EQ(brain().throttle.samples(), 0u);
}

}  // namespace
}  // namespace solar::drive::test
