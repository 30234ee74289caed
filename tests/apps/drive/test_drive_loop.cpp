// The drive loop on the simulated car: modes from the RC switch, lessons, failsafe reaction
// times, override, CAN input checking, telemetry, and model persistence with quarantine.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <random>
#include <vector>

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
            // Neutral as the servo and the ESC received it, not only as the record says.
            const solar::host_sim::Simulation& sim = car.dev->sim;
            for (const hal::Channel c : {hal::Channel::kSteering, hal::Channel::kThrottle})
                EXPECT_EQ(sim.servo_pulse(c), sim.servo_calibration(c).from_normalised(0.0))
                    << "channel " << static_cast<int>(hal::index(c));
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
    // Detectable once the camera timeout has passed since the last frame.
    const hal::StampNs detectable = last_frame + car.settings.safety.camera_timeout_ns;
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

TEST(DriveLoop, AFrozenReceiverFailsafesWithin100msOfTheTimeout) {
    // The receiver still says "valid", but its samples stop: the 100 ms timeout must act.
    Car car("loop");
    car.run_until(3);
    ASSERT_EQ(car.last.mode, Mode::kTeach);
    car.dev->sim.set_rc_frozen(true);
    const hal::StampNs last_sample = car.dev->sim.rc().stamp_ns;
    ASSERT_TRUE(car.dev->sim.rc().valid);
    const hal::StampNs detectable = last_sample + car.settings.safety.rc_timeout_ns;
    const hal::StampNs dt = time_to_failsafe(car, detectable, FailsafeCause::kRcLost);
    EXPECT_GE(dt, 0);
    EXPECT_LE(dt, 100 * kMs);
}

TEST(DriveLoop, MissingHeartbeatFailsafeWithin100ms) {
    SafetyConfig safety;
    safety.heartbeat_timeout_ns = 200 * kMs;
    safety.heartbeat_required = true;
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

TEST(DriveLoop, ARoutePriorLeansTheSteeringAndTheSpeedLimitCapsTheThrottle) {
    // Taught 30 s, then driving: a route prior must move the steering towards its side of the
    // data's mode (left = +1), and a speed limit must cap the learner's throttle.
    Car car("loop", 30, 120);
    car.run_until(31);
    Host host;
    host.speed_limit_mps = 0.6;
    host.sync(car);
    for (const auto& [route, sign] :
         {std::pair{can::RoutePrior::kLeft, 1.f}, std::pair{can::RoutePrior::kRight, -1.f}}) {
        int leaning = 0, steps = 0, capped = 0;
        for (int i = 0; i < 60; ++i) {
            can::Command c;
            c.route = route;
            c.speed_limit_mps = host.speed_limit_mps;
            car.dev->can.inject(host.command(c));
            const StepRecord r = car.step();
            if (r.mode != Mode::kAutoFull || !r.predicted) continue;
            ++steps;
            const float data_mode = r.mode_steer[static_cast<std::size_t>(r.chosen_mode)];
            EXPECT_GE(sign * (r.pred_steer_assoc - data_mode), -1e-6f) << "at " << r.stamp_ns;
            leaning += sign * (r.pred_steer_assoc - data_mode) > 0.01f ? 1 : 0;
            EXPECT_LE(r.out_throttle,
                      0.6f / static_cast<float>(car.settings.max_speed_mps) + 1e-6f);
            capped +=
                r.pred_throttle > 0.6f / static_cast<float>(car.settings.max_speed_mps) ? 1 : 0;
        }
        EXPECT_GT(steps, 40) << static_cast<int>(route);
        EXPECT_GT(leaning, steps / 2) << static_cast<int>(route);
        EXPECT_GT(capped, 0) << "the limit was below what the learner wanted";
    }
}

TEST(DriveLoop, OutputsAreRateLimitedAndAThrottleDropIsImmediate) {
    // The default: lock to lock (2 units) in 1/3 s, throttle rising at most 2 per second. The
    // person's smooth driving never reaches 6 per second, so the steering limit is checked at a
    // rate it does reach (0.5 per second: lock to lock in 4 s).
    EXPECT_EQ(Settings{}.steer_rate_per_s, 6.0);
    EXPECT_EQ(Settings{}.throttle_rise_per_s, 2.0);
    constexpr double kSteerRate = 0.5;
    Car car("loop", 20, 120, {}, temp_dir("rate"),
            [](Settings& s) { s.steer_rate_per_s = kSteerRate; });
    StepRecord prev = car.step();
    int steer_limited = 0, throttle_limited = 0;
    while (car.dev->sim.now_s() < 40) {
        const StepRecord r = car.step();
        const double dt_s = static_cast<double>(r.stamp_ns - prev.stamp_ns) * 1e-9;
        const double ds = std::abs(static_cast<double>(r.out_steer - prev.out_steer));
        const double dt = static_cast<double>(r.out_throttle - prev.out_throttle);
        EXPECT_LE(ds, kSteerRate * dt_s + 1e-5) << r.stamp_ns;
        EXPECT_LE(dt, 2.0 * dt_s + 1e-5) << r.stamp_ns;
        steer_limited += std::abs(ds - kSteerRate * dt_s) < 1e-5 ? 1 : 0;
        throttle_limited += std::abs(dt - 2.0 * dt_s) < 1e-5 ? 1 : 0;
        prev = r;
    }
    EXPECT_GT(throttle_limited, 0);  // at the start of teaching the stick jumps to cruise
    ASSERT_EQ(prev.mode, Mode::kAutoFull);
    ASSERT_GT(prev.out_throttle, 0.2f);
    Host host;
    host.sync(car);
    ASSERT_GT(car.last.out_throttle, 0.2f);
    // A lower speed limit takes effect on the very next step: falling is never delayed.
    host.speed_limit_mps = 0.3;
    car.dev->can.inject(host.keep());
    const StepRecord r = car.step();
    EXPECT_FLOAT_EQ(r.out_throttle, 0.3f / static_cast<float>(car.settings.max_speed_mps));
    // And a disarm zeroes both at once.
    car.dev->can.inject(host.command({can::ArmRequest::kDisarm}));
    const StepRecord off = car.step();
    EXPECT_EQ(off.out_steer, 0.f);
    EXPECT_EQ(off.out_throttle, 0.f);
    EXPECT_GT(steer_limited, 0);  // the steering was held back at least once
}

TEST(DriveLoop, AnUnsureCarAsksForHelpSlowsDownAndStopsWithNothingToSteerBy) {
    // Taught on the loop in even light, then switched on under shadow bands and exposure drift
    // and handed over at once: its self-assessment must say it is unsure. (Two ways at once
    // off: here the flag is the match's and the coherence's, replayed below from each step.)
    const std::string dir = taught_storage("unsure", 25);
    Car car("lighting", 0.5, 120, {}, dir, [](Settings& s) { s.ambiguity_frames = 0; });
    ASSERT_EQ(car.boot.steer.state, ModelState::kLoaded);
    const Settings& s = car.settings;
    // The README's and the DBC's figures: raised after 3 unsure steps, lowered after 10 sure
    // ones, the car's own throttle x 0.6 meanwhile.
    EXPECT_EQ(s.low_confidence_frames, 3);
    EXPECT_EQ(s.confident_frames, 10);
    EXPECT_EQ(s.cautious_throttle, 0.6);
    // The rule, replayed on every step: unsure for low_confidence_frames in a row raises the
    // flag, confident_frames sure ones clear it; lost from an unrecognised view until
    // confident_frames recognised ones (a step without a frame is neither; in the simulator
    // every frame gives features). No route prior is sent, so the coherence is always judged.
    int unsure_run = 0, sure_run = 0, recognised_run = 0;
    bool flag = false, lost = false;
    int flagged = 0, stopped = 0, cautious = 0, raised = 0, cleared = 0, found = 0;
    while (car.dev->sim.now_s() < 12) {
        // Two frames lost now and then (well inside the camera timeout): nothing to steer by.
        const double t = car.dev->sim.now_s();
        car.dev->sim.set_camera_stalled(t > 1 && std::fmod(t, 1.0) < 0.05);
        const StepRecord r = car.step();
        ASSERT_EQ(r.route, can::RoutePrior::kNone);
        const bool was_flagged = flag, was_lost = lost;
        const bool unrecognised = !r.predicted || r.match < r.match_lost;
        const bool unsure =
            unrecognised || r.match < r.match_flag || r.coherence < r.coherence_flag;
        if (unsure) {
            ++unsure_run, sure_run = 0;
            if (unsure_run >= s.low_confidence_frames) flag = true;
        } else {
            ++sure_run, unsure_run = 0;
            if (sure_run >= s.confident_frames) flag = false;
        }
        if (!r.have_frame) {
            // neither
        } else if (unrecognised) {
            lost = true, recognised_run = 0;
        } else if (lost && ++recognised_run >= s.confident_frames) {
            lost = false;
        }
        ASSERT_EQ(r.needs_supervision, flag) << r.stamp_ns;
        ASSERT_EQ(r.lost, lost) << r.stamp_ns;
        raised += flag && !was_flagged ? 1 : 0;
        cleared += was_flagged && !flag ? 1 : 0;
        found += was_lost && !lost ? 1 : 0;
        if (r.mode != Mode::kAutoFull) continue;
        // The thresholds of this step: the familiarity's (nothing is taught while the car drives
        // itself), at most match_low / coherence_low.
        const learn::Params& p = brain().steer.params();
        const auto th = brain().familiarity.thresholds(static_cast<float>(p.match_low),
                                                       static_cast<float>(p.coherence_low));
        EXPECT_EQ(r.match_flag, th.match_flag) << r.stamp_ns;
        EXPECT_EQ(r.match_lost, th.match_lost) << r.stamp_ns;
        EXPECT_EQ(r.coherence_flag, th.coherence_flag) << r.stamp_ns;
        EXPECT_LE(r.match_flag, static_cast<float>(p.match_low));
        EXPECT_LE(r.coherence_flag, static_cast<float>(p.coherence_low));
        flagged += r.needs_supervision ? 1 : 0;
        if (!r.predicted) {
            EXPECT_EQ(r.out_throttle, 0.f) << r.stamp_ns;
            ++stopped;
        } else if (r.needs_supervision) {
            const auto cautious_factor = static_cast<float>(s.cautious_throttle);
            EXPECT_LE(r.out_throttle, cautious_factor * r.pred_throttle + 1e-6f) << r.stamp_ns;
            ++cautious;
        }
    }
    EXPECT_GT(flagged, 10);
    EXPECT_GT(cautious, 10);
    EXPECT_GT(stopped, 0);
    // Both ways of each rule were exercised.
    EXPECT_GT(raised, 0);
    EXPECT_GT(cleared, 0);
    EXPECT_GT(found, 0);
    std::printf("flag raised %d and cleared %d times, lost episodes ended %d\n", raised, cleared,
                found);
}

TEST(DriveLoop, CanFeedbackChangesTheLinkage) {
    Car car("loop", 20, 120);
    car.run_until(22);
    ASSERT_EQ(car.last.mode, Mode::kAutoFull);
    Host host;
    host.sync(car);
    ASSERT_EQ(car.last.mode, Mode::kAutoFull);
    const std::vector<float> before(brain().steer.raw().begin(), brain().steer.raw().end());
    const std::uint64_t n0 = car.loop->counters().reinforcements;
    can::Command c;
    c.feedback = can::Feedback::kBad;
    c.speed_limit_mps = host.speed_limit_mps;
    car.dev->can.inject(host.command(c));
    const StepRecord r = car.step();
    ASSERT_TRUE(r.predicted);
    EXPECT_EQ(car.loop->counters().reinforcements, n0 + 1);
    int lowered = 0, raised = 0;
    for (std::size_t i = 0; i < before.size(); ++i) {
        lowered += brain().steer.raw()[i] < before[i] ? 1 : 0;
        raised += brain().steer.raw()[i] > before[i] ? 1 : 0;
    }
    EXPECT_GT(lowered, 100);  // the punished action's elements of the active inputs
    EXPECT_EQ(raised, 0);
}

TEST(DriveLoop, WhileTeachingTheModelIsSavedEvery30Seconds) {
    Car car("loop", 1e9, 120);
    std::vector<double> saved_s;
    while (car.dev->sim.now_s() < 100)
        if (car.step().saved) saved_s.push_back(car.dev->sim.now_s());
    ASSERT_EQ(saved_s.size(), 3u);
    const double frame_s = static_cast<double>(car.dev->sim.frame_period_ns()) * 1e-9;
    for (std::size_t i = 1; i < saved_s.size(); ++i)
        EXPECT_NEAR(saved_s[i] - saved_s[i - 1], 30.0, 1.5 * frame_s);
    EXPECT_EQ(car.loop->counters().saves, 3u);
}

TEST(DriveLoop, SelfReinforcementLearnsOnlyFromConfidentAutonomousSteps) {
    for (const double rate : {0.0, 0.0005}) {
        Car car("loop", 30, 120, {}, temp_dir("self"),
                [&](Settings& s) { s.self_reinforce_rate = rate; });
        car.run_until(30);
        const std::uint64_t samples0 = brain().steer.samples();
        const std::uint64_t lessons0 = car.loop->counters().lessons;
        const std::uint64_t self0 = car.loop->counters().self_reinforcements;
        int confident = 0;
        while (car.dev->sim.now_s() < 50) {
            const StepRecord r = car.step();
            if (r.self_reinforced) {
                EXPECT_EQ(r.mode, Mode::kAutoFull);
                EXPECT_FALSE(r.lesson);
                EXPECT_FALSE(r.needs_supervision);
                EXPECT_GE(r.match, static_cast<float>(brain().steer.params().match_high));
                EXPECT_GE(r.coherence, static_cast<float>(brain().steer.params().coherence_high));
                ++confident;
            }
        }
        const std::uint64_t self = car.loop->counters().self_reinforcements - self0;
        EXPECT_EQ(self, static_cast<std::uint64_t>(confident));
        // Every update of the linkage is a lesson or a self-reinforcement.
        EXPECT_EQ(brain().steer.samples() - samples0,
                  car.loop->counters().lessons - lessons0 + self);
        if (rate == 0.0) {
            EXPECT_EQ(self, 0u);
        } else {
            EXPECT_GT(self, 100u);
        }
    }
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
        std::ofstream(dir + "/drive.model") << "not a model at all";
        std::ofstream(dir + "/drive.model.rejected-1") << "an older refused file";
    }
    Car car("loop", 1e9, 120, {}, dir);
    EXPECT_EQ(car.boot.steer.state, ModelState::kRefused);
    EXPECT_EQ(car.boot.steer.error, learn::LoadError::kBadMagic);
    EXPECT_EQ(car.boot.steer.kept_name(), "drive.model.rejected-2");
    EXPECT_TRUE(car.boot.may_save);  // it is safe aside: the car's own saves may go on
    EXPECT_FALSE(std::filesystem::exists(dir + "/drive.model"));
    std::ifstream older(dir + "/drive.model.rejected-1"), kept(dir + "/drive.model.rejected-2");
    std::string a, b;
    std::getline(older, a), std::getline(kept, b);
    EXPECT_EQ(a, "an older refused file");  // never overwritten
    EXPECT_EQ(b, "not a model at all");
    EXPECT_EQ(brain().steer.samples(), 0u);
    // And it drives on: teaching fills the empty model.
    car.run_until(3);
    EXPECT_GT(brain().steer.samples(), 0u);
}

// A model file larger than any this build makes is refused before it is read whole: as another
// scalar's when its head says so (a float car's model on a fixed-point car, solar-drive-fixed),
// else as another size; either way kept aside.
TEST(DriveLoop, AnOversizedModelIsRefusedAsAnotherScalarsOrAnotherSize) {
    const std::string dir = temp_dir("oversized");
    {
        Car car("loop", 1e9, 120, {}, dir);
        car.run_until(3);
        car.dev->can.inject(can::pack(can::Command{can::ArmRequest::kDisarm}));
        ASSERT_TRUE(car.step().saved);
    }
    std::ifstream in(dir + "/drive.model", std::ios::binary);
    std::vector<char> raw((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::vector<std::byte> file(raw.size());
    std::memcpy(file.data(), raw.data(), raw.size());
    ASSERT_EQ(file.size(), Brain::kBufferBytes);
    // What a fixed build's smaller buffer holds of this float file: its head.
    const std::span<const std::byte> head(file.data(), file.size() / 4);
    EXPECT_EQ(oversized_reason<num::q16_16>(head), learn::LoadError::kScalarMismatch);
    EXPECT_EQ(oversized_reason<float>(head), learn::LoadError::kSizeMismatch);
    EXPECT_EQ(oversized_reason<num::q16_16>(head.first(30)), learn::LoadError::kSizeMismatch);
    std::vector<std::byte> junk(head.begin(), head.end());
    junk[0] = std::byte{'X'};
    EXPECT_EQ(oversized_reason<num::q16_16>(junk), learn::LoadError::kBadMagic);
    junk = {head.begin(), head.end()};
    junk[4] = std::byte{99};  // a pair version from the future
    EXPECT_EQ(oversized_reason<num::q16_16>(junk), learn::LoadError::kBadVersion);

    // On this (float) car: a float file with bytes after it is too large, not another scalar.
    {
        std::ofstream out(dir + "/drive.model", std::ios::binary | std::ios::app);
        out << "trailing bytes";
    }
    Car car("loop", 1e9, 120, {}, dir);
    EXPECT_EQ(car.boot.steer.state, ModelState::kRefused);
    EXPECT_EQ(car.boot.steer.error, learn::LoadError::kSizeMismatch);
    EXPECT_EQ(car.boot.steer.kept_name(), "drive.model.rejected-1");
    EXPECT_TRUE(std::filesystem::exists(dir + "/drive.model.rejected-1"));
}

// A fixed-point car's model file (solar-drive-fixed's: q16_16 learners, float regressions) on
// this float car: refused as another scalar's, kept aside, the car starts empty.
using FixedSteer = learn::QHebb<config::kInputs, config::kSteerChannels, num::q16_16>;
using FixedThrottle = learn::QHebb<config::kInputs, config::kThrottleChannels, num::q16_16>;
FixedSteer g_fixed_steer;  // static storage: they are large
FixedThrottle g_fixed_throttle;

TEST(DriveLoop, AFixedPointCarsModelIsRefusedAsAnotherScalars) {
    const std::string dir = temp_dir("fixedfile");
    learn::Params p = config::learner_params(), t = config::throttle_params();
    p.renormalise_below = t.renormalise_below = FixedSteer::default_params().renormalise_below;
    ASSERT_TRUE(g_fixed_steer.reset(p));
    ASSERT_TRUE(g_fixed_throttle.reset(t));
    const std::vector<std::byte> file = write_pair_file(dir, g_fixed_steer, g_fixed_throttle);
    ASSERT_LT(file.size(), Brain::kBufferBytes);  // it fits: read whole, refused by its header

    Car car("loop", 1e9, 120, {}, dir);
    EXPECT_EQ(car.boot.steer.state, ModelState::kRefused);
    EXPECT_EQ(car.boot.steer.error, learn::LoadError::kScalarMismatch);
    EXPECT_EQ(car.boot.throttle.error, learn::LoadError::kScalarMismatch);
    EXPECT_EQ(car.boot.steer.kept_name(), "drive.model.rejected-1");
    EXPECT_EQ(std::filesystem::file_size(dir + "/drive.model.rejected-1"), file.size());
    EXPECT_EQ(brain().steer.samples(), 0u);
}

TEST(DriveLoop, AfterARebootTheLocalRegressionsAreAsSaved) {
    // The models and the local regressions are saved together: after a reboot the car steers
    // with what it had learnt, regressions included (before [5] a reboot lost them).
    const std::string dir = taught_storage("reboot", 25);
    auto saved_ptr = std::make_unique<Brain>();  // what the file holds, read apart from the loop
    Brain& saved = *saved_ptr;
    {
        posix::StorageFile s(dir, posix::StorageFile::Completion::kInline);
        const PairReport r = load_models(s, kModelName, saved);
        ASSERT_TRUE(r.regression_loaded);
    }
    Car car("loop", 0.5, 120, {}, dir);
    ASSERT_EQ(car.boot.steer.state, ModelState::kLoaded);
    ASSERT_TRUE(car.boot.regression_loaded);
    double trained = 0;
    for (int k = 0; k < config::kSteerChannels; ++k) {
        trained += static_cast<double>(brain().regression.channel_weight(k));
        EXPECT_EQ(brain().regression.channel_weight(k), saved.regression.channel_weight(k));
        EXPECT_EQ(brain().regression.coefficients(k), saved.regression.coefficients(k));
        EXPECT_EQ(brain().regression.covariance(k), saved.regression.covariance(k));
    }
    EXPECT_GT(trained, 200);  // the teaching reached the regressions, and they came back
    // And the car uses them: where a channel trained, its answer differs from the association's.
    int autonomous = 0, refined = 0;
    while (car.dev->sim.now_s() < 8) {
        const StepRecord r = car.step();
        if (r.mode != Mode::kAutoFull || !r.predicted) continue;
        ++autonomous;
        refined += std::abs(r.pred_steer - r.pred_steer_assoc) > 1e-3f ? 1 : 0;
    }
    EXPECT_GT(autonomous, 100);
    EXPECT_GT(refined, autonomous / 2);
}

// The model file saved in `dir`, and writing one there in its place (older versions).
std::vector<char> model_file(const std::string& dir) {
    std::ifstream f(dir + "/drive.model", std::ios::binary);
    return {std::istreambuf_iterator<char>(f), {}};
}
void replace_model_file(const std::string& dir, const std::vector<char>& bytes) {
    std::ofstream f(dir + "/drive.model", std::ios::binary | std::ios::trunc);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

TEST(DriveLoop, AVersionOneModelFileStillLoadsWithEmptyRegressions) {
    // A file from before the regressions were saved: 16-byte header, version 1, two models.
    const std::string dir = taught_storage("v1", 10);
    const std::vector<char> v2 = model_file(dir);
    ASSERT_EQ(v2.size(), Brain::kBufferBytes);
    std::vector<char> v1(v2.begin(), v2.begin() + 16);
    v1[4] = 1;
    v1.insert(v1.end(), v2.begin() + kPairHeaderBytes,
              v2.begin() + static_cast<std::ptrdiff_t>(kPairHeaderBytes + Brain::kSteerBytes +
                                                       Brain::kThrottleBytes));
    replace_model_file(dir, v1);
    Car car("loop", 1e9, 120, {}, dir);
    EXPECT_EQ(car.boot.steer.state, ModelState::kLoaded);
    EXPECT_EQ(car.boot.throttle.state, ModelState::kLoaded);
    EXPECT_FALSE(car.boot.regression_loaded);
    EXPECT_GT(brain().steer.samples(), 200u);
    EXPECT_EQ(brain().regression.channel_weight(config::kSteerChannels / 2), 0.f);
}

TEST(DriveLoop, AVersionTwoModelFileStillLoadsWithEmptyFamiliarity) {
    // A file from before the familiarity was saved: version 2, its last header word 0.
    const std::string dir = taught_storage("v2", 25);
    const std::vector<char> v3 = model_file(dir);
    ASSERT_EQ(v3.size(), Brain::kBufferBytes);
    std::vector<char> v2(v3.begin(),
                         v3.end() - static_cast<std::ptrdiff_t>(Brain::kFamiliarityBytes));
    v2[4] = 2;
    std::fill(v2.begin() + 20, v2.begin() + 24, '\0');
    replace_model_file(dir, v2);
    Car car("loop", 1e9, 120, {}, dir);
    EXPECT_EQ(car.boot.steer.state, ModelState::kLoaded);
    EXPECT_TRUE(car.boot.regression_loaded);
    EXPECT_FALSE(car.boot.familiarity_loaded);
    EXPECT_EQ(brain().familiarity.lessons(), 0u);
    const StepRecord r = car.step();
    EXPECT_FALSE(r.familiarity_relative);  // the absolute thresholds, until it is taught again
    EXPECT_EQ(r.match_lost, static_cast<float>(config::learner_params().match_low));
}

// A model file with n bytes of the steering (or throttle) model's blob (offsets as in
// model_io.hpp) replaced and that blob's CRC made right again: a file another build would have
// written.
std::vector<char> with_model_bytes(std::vector<char> f, bool throttle, std::size_t at,
                                   const void* bytes, std::size_t n) {
    const std::size_t blob_bytes = throttle ? Brain::kThrottleBytes : Brain::kSteerBytes;
    char* blob = f.data() + kPairHeaderBytes + (throttle ? Brain::kSteerBytes : 0);
    std::memcpy(blob + at, bytes, n);
    const std::uint32_t crc = learn::crc32(
        std::span<const std::byte>(reinterpret_cast<const std::byte*>(blob), blob_bytes - 4));
    std::memcpy(blob + blob_bytes - 4, &crc, 4);
    return f;
}

TEST(DriveLoop, AModelTaughtWithThePlainDivergenceLoadsAndPredictsWithTheCube) {
    // A file from before the steering's divergence was cubed: the same lessons, power 1 in
    // its header. The power only weighs the inputs at prediction time, so the car keeps what
    // it learned and votes with the build's power (its familiarity, made of the other power's
    // votes, starts empty); any other parameter still refuses it.
    const std::string dir = taught_storage("adopted-power", 25);
    const std::vector<char> cubed = model_file(dir);
    const auto with_steer_byte = [&](std::size_t at, char value) {
        return with_model_bytes(cubed, false, at, &value, 1);
    };
    ASSERT_EQ(cubed[kPairHeaderBytes + 106], 3);
    StepRecord as_saved;
    {
        Car car("loop", 1e9, 120, {}, dir);
        ASSERT_EQ(car.boot.steer.state, ModelState::kLoaded);
        EXPECT_FALSE(car.boot.power_adopted);
        EXPECT_TRUE(car.boot.familiarity_loaded);
        as_saved = car.step();
        ASSERT_TRUE(as_saved.predicted);
    }
    replace_model_file(dir, with_steer_byte(106, 1));
    {
        Car car("loop", 1e9, 120, {}, dir);
        ASSERT_EQ(car.boot.steer.state, ModelState::kLoaded);
        EXPECT_TRUE(car.boot.power_adopted);
        EXPECT_EQ(brain().steer.params().divergence_power,
                  config::learner_params().divergence_power);
        EXPECT_GT(brain().steer.samples(), 500u);
        // Its familiarity was made of the other power's votes: it starts again.
        EXPECT_FALSE(car.boot.familiarity_loaded);
        EXPECT_EQ(brain().familiarity.lessons(), 0u);
        // The same first step as the file it was patched from: the same vote, the cubed one.
        const StepRecord r = car.step();
        ASSERT_TRUE(r.predicted);
        EXPECT_EQ(r.n_modes, as_saved.n_modes);
        EXPECT_EQ(r.mode_steer, as_saved.mode_steer);
        EXPECT_EQ(r.mode_evidence, as_saved.mode_evidence);
        // ... which the file's own power would not have given on this frame.
        config::SteerLearner::Output cubed_vote, plain_vote;
        ASSERT_TRUE(brain().steer.predict(brain().features.input, cubed_vote));
        ASSERT_TRUE(brain().steer.predict(brain().features.input, plain_vote, 1));
        EXPECT_NE(cubed_vote, plain_vote);
    }
    // The same file with another weighting (byte 104) is another model: refused, kept aside.
    replace_model_file(dir, with_steer_byte(104, 1));
    Car car("loop", 1e9, 120, {}, dir);
    EXPECT_EQ(car.boot.steer.state, ModelState::kRefused);
    EXPECT_TRUE(std::filesystem::exists(dir + "/drive.model.rejected-1"));
}

TEST(DriveLoop, AModelTaughtWithAnotherLearningRateKeepsWhatItLearnedAndLearnsWithTheBuilds) {
    // A file from before the throttle's γ was 0.0005 (0.002 at offset 24 of its blob): the rate
    // only weighs lessons still to come, so the car keeps both models and the familiarity,
    // predicts exactly as from the file it was patched from, and learns with the build's rate.
    const std::string dir = taught_storage("adopted-rate", 25);
    const std::vector<char> file = model_file(dir);
    StepRecord as_saved;
    {
        Car car("loop", 1e9, 120, {}, dir);
        ASSERT_EQ(car.boot.steer.state, ModelState::kLoaded);
        EXPECT_FALSE(car.boot.rates_adopted);
        as_saved = car.step();
        ASSERT_TRUE(as_saved.predicted);
    }
    double saved_gamma = 0;  // where model_io.hpp says γ is
    std::memcpy(&saved_gamma, file.data() + kPairHeaderBytes + Brain::kSteerBytes + 24,
                sizeof saved_gamma);
    ASSERT_EQ(saved_gamma, config::throttle_params().gamma);
    const double old_gamma = 0.002;
    ASSERT_NE(old_gamma, config::throttle_params().gamma);
    replace_model_file(dir, with_model_bytes(file, true, 24, &old_gamma, sizeof old_gamma));
    Car car("loop", 1e9, 120, {}, dir);
    ASSERT_EQ(car.boot.steer.state, ModelState::kLoaded);
    ASSERT_EQ(car.boot.throttle.state, ModelState::kLoaded);
    EXPECT_TRUE(car.boot.rates_adopted);
    EXPECT_FALSE(car.boot.power_adopted);
    EXPECT_TRUE(car.boot.familiarity_loaded);
    EXPECT_GT(brain().familiarity.lessons(), 0u);
    EXPECT_EQ(brain().throttle.params(), config::throttle_params());
    EXPECT_GT(brain().throttle.samples(), 500u);
    const StepRecord r = car.step();
    ASSERT_TRUE(r.predicted);
    EXPECT_EQ(r.pred_throttle, as_saved.pred_throttle);
    EXPECT_EQ(r.mode_steer, as_saved.mode_steer);
    EXPECT_FALSE(std::filesystem::exists(dir + "/drive.model.rejected-1"));
}

TEST(DriveLoop, TheSelfAssessmentsReferenceSurvivesAReboot) {
    // Taught 25 s on photographed rock among grass, whose taught views match the learner's
    // expectation worse than match_low: the thresholds are this road's own, lower ones, and the
    // rebooted car judges by them too, so it drives on instead of standing in failsafe.
    const std::string dir = temp_dir("familiarity");
    const std::string track = "suite/lighting_photo";
    {
        Car car(track, 1e9, 120, {}, dir);
        car.run_until(25);
        car.dev->can.inject(can::pack(can::Command{can::ArmRequest::kDisarm}));
        ASSERT_TRUE(car.step().saved);
    }
    const auto match_low = static_cast<float>(config::learner_params().match_low);
    Car car(track, 0.5, 120, {}, dir);
    ASSERT_TRUE(car.boot.familiarity_loaded);
    EXPECT_GT(brain().familiarity.lessons(), 300u);
    int autonomous = 0, failsafe = 0;
    while (car.dev->sim.now_s() < 20) {
        const StepRecord r = car.step();
        ASSERT_TRUE(r.familiarity_relative) << r.stamp_ns;
        EXPECT_LT(r.match_flag, match_low) << r.stamp_ns;
        EXPECT_LT(r.match_lost, r.match_flag) << r.stamp_ns;
        autonomous += r.mode == Mode::kAutoFull ? 1 : 0;
        failsafe += r.mode == Mode::kFailsafe ? 1 : 0;
    }
    EXPECT_EQ(failsafe, 0);
    EXPECT_GT(autonomous, 500);
}

TEST(DriveLoop, ACorruptRegressionRefusesTheWholeFile) {
    const std::string dir = taught_storage("regression-corrupt", 10);
    {
        std::fstream f(dir + "/drive.model", std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(static_cast<std::streamoff>(kPairHeaderBytes + Brain::kSteerBytes +
                                            Brain::kThrottleBytes + 100));
        f.put('\x55');
    }
    Car car("loop", 1e9, 120, {}, dir);
    EXPECT_EQ(car.boot.steer.state, ModelState::kRefused);
    EXPECT_EQ(car.boot.regression_error, learn::LoadError::kBadChecksum);
    EXPECT_FALSE(car.boot.regression_loaded);
    EXPECT_EQ(brain().steer.samples(), 0u);
    EXPECT_TRUE(std::filesystem::exists(dir + "/drive.model.rejected-1"));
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

TEST(DriveLoop, ACorruptThrottleModelRefusesThePair) {
    const std::string dir = taught_storage("throttle-corrupt", 10);
    {
        // A byte inside the throttle model (after the pair header and the steering model).
        std::fstream f(dir + "/drive.model", std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(static_cast<std::streamoff>(kPairHeaderBytes + Brain::kSteerBytes + 200));
        f.put('\x55');
    }
    Car car("loop", 1e9, 120, {}, dir);
    EXPECT_EQ(car.boot.throttle.state, ModelState::kRefused);
    EXPECT_EQ(car.boot.throttle.error, learn::LoadError::kBadChecksum);
    // The sound steering model is not used without its partner: a pair or nothing.
    EXPECT_EQ(car.boot.steer.state, ModelState::kRefused);
    EXPECT_EQ(car.boot.steer.error, learn::LoadError::kOk);
    EXPECT_EQ(car.boot.throttle.kept_name(), "drive.model.rejected-1");
    EXPECT_TRUE(std::filesystem::exists(dir + "/drive.model.rejected-1"));
    EXPECT_EQ(brain().steer.samples(), 0u);
    EXPECT_EQ(brain().throttle.samples(), 0u);
}

}  // namespace
}  // namespace solar::drive::test
