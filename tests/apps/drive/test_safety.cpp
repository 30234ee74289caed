// The safety model on a simulated car with misbehaving devices (apps/drive/README.md, "Safety
// model"): CAN disarm never lost, failsafes bounded in time, nothing fails open, persistence
// never overwrites what it could not read.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <utility>
#include <vector>

#include "harsh_board.hpp"

namespace solar::drive::test {
namespace {

constexpr hal::StampNs kMs = hal::kNsPerMs;

bool is_auto(Mode m) {
    return m == Mode::kAutoFull || m == Mode::kAutoSteer;
}

// Every file in `dir` with its bytes.
std::map<std::string, std::string> snapshot(const std::string& dir) {
    std::map<std::string, std::string> files;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        std::ifstream in(e.path(), std::ios::binary);
        files[e.path().filename().string()] =
            std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    return files;
}

// ---- 2: a CAN disarm is never lost -------------------------------------------------------

TEST(Safety, ACanDisarmIsHonouredWhateverItsCounter) {
    for (const int skip : {1, 0}) {  // one command lost on the bus; the same counter again
        HarshCar car("loop");
        Host host;
        car.run_until(2);
        host.sync(car);
        ASSERT_EQ(car.last.mode, Mode::kTeach);
        if (skip == 1) ++host.cmd_counter;
        if (skip == 0) --host.cmd_counter;
        car.dev->can.inject(host.command({can::ArmRequest::kDisarm}));
        EXPECT_EQ(car.step().mode, Mode::kDisarmed) << "skip " << skip;
        EXPECT_TRUE(car.servos_neutral());
        car.run_until(car.dev->sim.now_s() + 1);  // the switch still says teach
        EXPECT_EQ(car.last.mode, Mode::kDisarmed);
    }
}

TEST(Safety, ACanDisarmIsNotLostToALaterCommandInTheSameStep) {
    HarshCar car("loop");
    Host host;
    car.run_until(2);
    host.sync(car);
    ASSERT_EQ(car.last.mode, Mode::kTeach);
    car.dev->can.inject(host.command({can::ArmRequest::kDisarm}));
    can::Command route;
    route.route = can::RoutePrior::kLeft;
    route.speed_limit_mps = 5;
    car.dev->can.inject(host.command(route));
    EXPECT_EQ(car.step().mode, Mode::kDisarmed);
    EXPECT_TRUE(car.servos_neutral());
}

TEST(Safety, ACanDisarmStandsWithin100msUnderAFlood) {
    HarshCar car("loop");
    Host host;
    car.run_until(2);
    host.sync(car);
    ASSERT_EQ(car.last.mode, Mode::kTeach);
    hal::CanFrame junk;
    junk.id = 0x050;  // another node's traffic, at a higher priority than ours
    junk.dlc = 8;
    auto flood = [&] {
        for (int i = 0; i < 60; ++i) car.dev->can.inject(junk);
    };
    for (int i = 0; i < 10; ++i) {
        flood();
        car.step();
    }
    flood();
    car.dev->can.inject(host.command({can::ArmRequest::kDisarm}));
    const hal::StampNs sent = car.dev->sim.now_ns();
    hal::StampNs took = -1;
    for (int i = 0; i < 30 && took < 0; ++i) {
        flood();
        const StepRecord r = car.step();
        if (r.mode == Mode::kDisarmed && car.servos_neutral()) took = r.stamp_ns - sent;
    }
    ASSERT_GE(took, 0) << "the disarm was lost in the flood";
    EXPECT_LE(took, 100 * kMs);
}

// ---- 3: low confidence stops the car within its bound ------------------------------------

// A copy of the bundled `scenario` with its ground materials replaced (`from` -> `to`, each
// as written in the JSON), in `dir`.
std::string regrounded(const std::string& scenario, const std::string& dir,
                       const std::vector<std::pair<std::string, std::string>>& swaps) {
    const std::string out = dir + "/unfamiliar.json";
    std::ifstream in(solar::host_sim::resolve_scenario(scenario));
    std::string json((std::istreambuf_iterator<char>(in)), {});
    for (const auto& [from, to] : swaps) {
        const std::size_t at = json.find(from);
        EXPECT_NE(at, std::string::npos) << from;
        if (at != std::string::npos) json.replace(at, from.size(), to);
    }
    std::ofstream(out) << json;
    return out;
}

// Switched on with the model in `dir` on the `unfamiliar` track and handed over at once: where
// it does not recognise the view for 1 s while it steers, it must stop (a failsafe, left only
// through the switch); before that it slows and asks. `relative`: the model carries enough
// taught views for thresholds of its own, below match_low.
void expect_lost_car_failsafes_within_bound(const std::string& dir, const std::string& unfamiliar,
                                            bool relative) {
    HarshCar car(unfamiliar, {}, 0.5, dir);
    ASSERT_EQ(car.boot.steer.state, ModelState::kLoaded);
    ASSERT_TRUE(car.boot.familiarity_loaded);
    // Lost: the self-assessment does not recognise the view (match below the lost threshold)
    // or there is nothing to steer by; an episode ends after confident_frames recognised
    // frames; steps without a frame count neither way. The clock runs while the learner steers.
    const hal::StampNs bound = car.settings.safety.lost_timeout_ns;
    const hal::StampNs step = car.settings.safety.frame_period_ns;
    const learn::Params& p = brain().steer.params();
    const auto match_low = static_cast<float>(p.match_low);
    hal::StampNs lost_since = -1, steering_since = -1;
    int recognised = 0, cautious = 0, failsafes = 0, unrecognised_views = 0;
    Mode before = Mode::kDisarmed;
    while (car.dev->sim.now_s() < 20 && failsafes == 0) {
        const StepRecord r = car.step();
        if (!is_auto(before)) steering_since = r.stamp_ns;
        const hal::StampNs lost_for =
            lost_since >= 0 ? r.stamp_ns - std::max(lost_since, steering_since) : 0;
        if (r.mode == Mode::kFailsafe) {
            EXPECT_EQ(r.cause, FailsafeCause::kLowConfidence);
            EXPECT_TRUE(is_auto(before));
            EXPECT_GE(lost_for, bound);  // not before its time
            EXPECT_TRUE(car.servos_neutral());
            ++failsafes;
        } else if (is_auto(r.mode)) {
            // Driving on although lost for longer than the bound and a step: a failure.
            EXPECT_LE(lost_for, bound + step) << "lost and still driving";
        }
        // The thresholds are the model's (nothing is taught while the car drives itself).
        if (is_auto(r.mode)) {
            const auto th =
                brain().familiarity.thresholds(match_low, static_cast<float>(p.coherence_low));
            EXPECT_EQ(r.match_lost, th.match_lost) << r.stamp_ns;
            EXPECT_EQ(r.familiarity_relative, th.relative);
            EXPECT_TRUE(th.relative);
            if (relative) {
                EXPECT_LT(r.match_lost, match_low);
            } else {
                EXPECT_EQ(r.match_lost, match_low);
            }
        }
        const bool unrecognised = !r.predicted || r.match < r.match_lost;
        unrecognised_views += r.predicted && unrecognised ? 1 : 0;
        if (!r.have_frame) {
            // neither
        } else if (unrecognised) {
            if (lost_since < 0) lost_since = r.stamp_ns;
            recognised = 0;
        } else if (lost_since >= 0 && ++recognised >= car.settings.confident_frames) {
            lost_since = -1;
        }
        EXPECT_EQ(r.lost, lost_since >= 0) << r.stamp_ns;
        if (is_auto(r.mode) && r.needs_supervision && r.predicted) {
            EXPECT_LE(r.out_throttle,
                      static_cast<float>(car.settings.cautious_throttle) * r.pred_throttle + 1e-6f);
            ++cautious;
        }
        before = r.mode;
    }
    EXPECT_EQ(failsafes, 1);
    EXPECT_GT(cautious, 0);
    EXPECT_GT(unrecognised_views, 0);  // lost by the match, not only for want of a prediction
    // Recognising the road again does not restart it: only the switch does.
    car.run_until(car.dev->sim.now_s() + 3);
    EXPECT_EQ(car.last.mode, Mode::kFailsafe);
}

TEST(Safety, ALostCarFailsafesWithinItsBound) {
    // Taught on the loop's asphalt among grass, switched on on the same shape of road in
    // dirt among sand, under shadow bands and exposure drift (a view it has never seen, which
    // its self-assessment recognises as such: match 0.79-0.83). Concrete among sand, which
    // this test drove on before, is never seen either, but the self-assessment does not tell
    // it (match 0.88-0.98 against 0.9: the README's safety limit): a car was lost there only
    // in 1-s dips of the match, and one that keeps to the road better (the cubed divergence)
    // not at all, which tested the steering, not the failsafe bound.
    // Its taught views matched better than match_low, so that is its lost threshold. (Asphalt
    // under the shadows alone no longer loses it for 1 s: its regressions are kept across the
    // reboot since [5].)
    const std::string dir = taught_storage("harsh-unsure", 25);
    expect_lost_car_failsafes_within_bound(
        dir, regrounded("lighting", dir, {{"\"asphalt\"", "\"dirt\""}, {"\"grass\"", "\"sand\""}}),
        false);
}

// ---- 4: saving never holds the outputs ----------------------------------------------------

TEST(Safety, SavingOnASlowCardNeverHoldsTheServos) {
    Faults f;
    f.storage_latency_ns = 300 * kMs;  // per write
    const std::string dir = temp_dir("slow-card");
    HarshCar car("loop", f, 1e9, dir);
    car.run_until(70);  // armed (teaching) for more than two save periods
    EXPECT_LE(car.dev->servo.max_gap_ns, 100 * kMs);
    EXPECT_GE(car.loop->counters().saves, 2u);
    EXPECT_EQ(car.loop->counters().save_failures, 0u);
    EXPECT_NE(car.last.mode, Mode::kFailsafe);
    // What it saved is a model the next boot loads.
    const std::uint64_t lessons = car.loop->counters().lessons;
    HarshCar again("loop", {}, 1e9, dir);
    EXPECT_EQ(again.boot.steer.state, ModelState::kLoaded);
    EXPECT_GT(brain().steer.samples(), lessons / 3);
}

// ---- 5: a bad mode channel is refused at boot ---------------------------------------------

TEST(Safety, AModeChannelThatIsNotASwitchIsRefusedAtBoot) {
    for (const std::size_t ch : {std::size_t{9}, std::size_t{0}, std::size_t{1}}) {
        Faults f;
        f.mode_channel = ch;
        HarshCar car("loop", f, 2);  // the teacher's switch goes to teach, then auto at 2 s
        EXPECT_FALSE(car.boot.refused.empty()) << "channel " << ch;
        int armed = 0;
        while (car.dev->sim.now_s() < 5) {
            const StepRecord r = car.step();
            armed += r.mode != Mode::kDisarmed ? 1 : 0;
            EXPECT_TRUE(car.servos_neutral());
        }
        EXPECT_EQ(armed, 0) << "channel " << ch;
    }
}

// ---- 6: a stale camera in time, and a camera wait that overshoots ------------------------

class StaleCamera : public ::testing::TestWithParam<double> {};

TEST_P(StaleCamera, IsNeutralWithinItsTimeoutOfTheLastFrame) {
    HarshCar car("loop", {}, 1e9, temp_dir("stale"), GetParam());
    car.run_until(3);
    ASSERT_EQ(car.last.mode, Mode::kTeach) << "a healthy camera at " << GetParam() << " fps";
    // One dropped frame is not yet a dead camera.
    car.dev->sim.set_camera_stalled(true);
    ASSERT_FALSE(car.step().have_frame);
    car.dev->sim.set_camera_stalled(false);
    car.run_until(car.dev->sim.now_s() + 0.5);
    ASSERT_EQ(car.last.mode, Mode::kTeach) << "one frame dropped at " << GetParam() << " fps";
    const hal::StampNs last_frame = car.dev->sim.frame_stamp_ns();
    car.dev->sim.set_camera_stalled(true);
    hal::StampNs neutral_at = -1;
    for (int i = 0; i < 200 && neutral_at < 0; ++i) {
        const StepRecord r = car.step();
        if (r.mode == Mode::kFailsafe && car.servos_neutral()) {
            EXPECT_EQ(r.cause, FailsafeCause::kStaleCamera);
            neutral_at = r.stamp_ns;
        }
    }
    ASSERT_GE(neutral_at, 0);
    // The timeout counts from the last frame; the reaction adds less than a physics step.
    EXPECT_LE(neutral_at - last_frame, car.settings.safety.camera_timeout_ns + 5 * kMs)
        << GetParam() << " fps";
}

INSTANTIATE_TEST_SUITE_P(Fps, StaleCamera, ::testing::Values(10.0, 30.0));

TEST(Safety, ACameraWaitPastItsDeadlineIsAnOverrun) {
    HarshCar car("loop");
    car.run_until(3);
    ASSERT_EQ(car.last.mode, Mode::kTeach);
    car.faults.camera_overshoot_ns = 80 * kMs;  // budget 50 ms
    car.step();
    car.faults.camera_overshoot_ns = 0;
    EXPECT_EQ(car.loop->counters().late_camera_waits, 1u);
    // The loop can act only once the wait has returned: on the very next step.
    const StepRecord r = car.step();
    EXPECT_EQ(r.mode, Mode::kFailsafe) << "a camera that blocked 80 ms past its deadline";
    EXPECT_EQ(r.cause, FailsafeCause::kLoopOverrun);
    EXPECT_TRUE(car.servos_neutral());
}

// ---- 7, 8: heartbeats must count, and a CAN arm needs them --------------------------------

TEST(Safety, ACanArmNeedsHeartbeatsAndAStuckHostFailsafes) {
    HarshCar car("loop", {}, 20);
    Host host;
    car.run_until(22);
    host.sync(car);
    ASSERT_EQ(car.last.mode, Mode::kAutoFull);
    car.dev->can.inject(host.command({can::ArmRequest::kDisarm}));
    ASSERT_EQ(car.step().mode, Mode::kDisarmed);
    // The host wants the car back, but sends no heartbeats: refused.
    for (int i = 0; i < 10; ++i) {
        can::Command arm{can::ArmRequest::kArm};
        arm.speed_limit_mps = 5;
        car.dev->can.inject(host.command(arm));
        EXPECT_EQ(car.step().mode, Mode::kDisarmed);
    }
    EXPECT_GT(car.loop->modes().refused_arms(), 0u);
    // With heartbeats it may.
    for (int i = 0; i < 10; ++i) {
        car.dev->can.inject(host.heartbeat());
        can::Command arm{can::ArmRequest::kArm};
        arm.speed_limit_mps = 5;
        car.dev->can.inject(host.command(arm));
        car.step();
    }
    ASSERT_EQ(car.last.mode, Mode::kAutoFull);
    // The host hangs, repeating one heartbeat: that is no heartbeat.
    const hal::CanFrame stuck = host.heartbeat();
    const hal::StampNs hung_at = car.dev->sim.now_ns();
    hal::StampNs took = -1;
    for (int i = 0; i < 60 && took < 0; ++i) {
        car.dev->can.inject(stuck);
        const StepRecord r = car.step();
        if (r.mode == Mode::kFailsafe) {
            EXPECT_EQ(r.cause, FailsafeCause::kHeartbeatLost);
            EXPECT_TRUE(car.servos_neutral());
            took = r.stamp_ns - hung_at;
        }
    }
    ASSERT_GE(took, 0) << "a host repeating one heartbeat kept the car alive";
    EXPECT_LE(took, car.settings.safety.heartbeat_timeout_ns + 100 * kMs);
}

// ---- 9: the speed limit fails closed ------------------------------------------------------

TEST(Safety, TheSpeedLimitFailsClosed) {
    HarshCar car("loop", {}, 20);
    Host host;
    host.speed_limit_mps = 0.6;
    const float cap = 0.6f / static_cast<float>(car.settings.max_speed_mps);
    // Before any command from a host, the car's own throttle is not limited.
    float fastest = 0;
    while (car.dev->sim.now_s() < 22) fastest = std::max(fastest, car.step().out_throttle);
    EXPECT_GT(fastest, cap);
    host.sync(car);
    ASSERT_EQ(car.last.mode, Mode::kAutoFull);
    for (int i = 0; i < 10; ++i) {
        car.dev->can.inject(host.keep());
        const StepRecord r = car.step();
        EXPECT_LE(r.out_throttle, cap + 1e-6f);
    }
    ASSERT_GT(car.last.out_throttle, 0.f);
    // A command that says only where to go carries the limit 0: stand still.
    for (int i = 0; i < 5; ++i) {
        can::Command route;
        route.route = can::RoutePrior::kLeft;
        car.dev->can.inject(host.command(route));
        const StepRecord r = car.step();
        EXPECT_EQ(r.out_throttle, 0.f) << "step " << i;
    }
}

// ---- 10: the transmit whitelist is the board's contract; our ids from others are faults ---

struct BusWithoutWhitelist {
    hal::Status send(const hal::CanFrame&) noexcept { return hal::Status::kOk; }
    hal::Status receive(hal::CanFrame&, hal::StampNs) noexcept { return hal::Status::kTimeout; }
    hal::Status set_filters(std::span<const hal::CanFilter>) noexcept { return hal::Status::kOk; }
    [[nodiscard]] hal::CanCounters counters() const noexcept { return {}; }
    [[nodiscard]] hal::BusState state() const noexcept { return hal::BusState::kActive; }
};

TEST(Safety, TheTransmitWhitelistIsPartOfTheBoardContract) {
    EXPECT_FALSE(hal::CanBus<BusWithoutWhitelist>);
    EXPECT_TRUE(hal::CanBus<hal::CanLoopback<>>);
    // A bus that refuses the whitelist, or to pass every frame to the receiver: no arming.
    for (const bool whitelist : {true, false}) {
        Faults f;
        f.whitelist_fails = whitelist;
        f.filters_fail = !whitelist;
        HarshCar car("loop", f, 2);
        EXPECT_FALSE(car.boot.refused.empty()) << (whitelist ? "whitelist" : "filters");
        int armed = 0;
        while (car.dev->sim.now_s() < 4) armed += car.step().mode != Mode::kDisarmed ? 1 : 0;
        EXPECT_EQ(armed, 0) << (whitelist ? "whitelist" : "filters");
    }
}

TEST(Safety, FramesWithOurIdsFromAnotherNodeAreFaults) {
    HarshCar car("loop");
    car.run_until(2);
    const std::uint32_t dropped0 = car.loop->can_counters().dropped();
    for (const std::uint32_t id : {can::kIdTelemetry, can::kIdStatus}) {
        hal::CanFrame imposter = can::frame_for(id);
        for (int i = 0; i < 5; ++i) car.dev->can.inject(imposter);
    }
    const StepRecord r = car.step();
    EXPECT_EQ(car.loop->can_counters().dropped(), dropped0 + 10);
    EXPECT_EQ(r.mode, Mode::kTeach);
    // The car's own frames are not heard back as faults.
    car.run_until(3);
    EXPECT_EQ(car.loop->can_counters().dropped(), dropped0 + 10);
}

// ---- 11: persistence never overwrites what it could not read ------------------------------

TEST(Safety, AModelThatCouldNotBeReadIsNeverOverwritten) {
    const std::string dir = taught_storage("unreadable", 10);
    const auto before = snapshot(dir);
    ASSERT_FALSE(before.empty());
    Faults f;
    f.read_io_error = true;
    {
        HarshCar car("loop", f, 1e9, dir);
        EXPECT_EQ(car.boot.steer.state, ModelState::kUnreadable);
        car.run_until(40);  // a periodic save is due at 30 s
        Host host;
        car.dev->can.inject(host.command({can::ArmRequest::kDisarm}));
        car.step();  // and one on disarm
        EXPECT_GT(car.loop->counters().lessons, 500u);
        EXPECT_GE(car.loop->counters().saves_blocked, 2u);
    }
    EXPECT_EQ(snapshot(dir), before);
}

TEST(Safety, ARefusedModelThatCannotBeKeptAsideIsNeverOverwritten) {
    // Kept aside by renaming: the rename fails, or all 999 quarantine names are taken.
    for (const bool names_taken : {false, true}) {
        const std::string dir = temp_dir(names_taken ? "names-taken" : "rename-fails");
        for (const std::string_view name : {kModelName, std::string_view("steer.sqhb")}) {
            std::ofstream(dir + "/" + std::string(name)) << "someone's model, damaged";
            for (int n = 1; names_taken && n < 1000; ++n)
                std::ofstream(dir + "/" + std::string(name) + ".rejected-" + std::to_string(n))
                    << "an older one";
        }
        const auto before = snapshot(dir);
        Faults f;
        f.rename_fails = !names_taken;
        {
            HarshCar car("loop", f, 1e9, dir);
            EXPECT_EQ(car.boot.steer.state, ModelState::kRefused);
            EXPECT_TRUE(car.boot.steer.kept_name().empty());
            car.run_until(40);  // a periodic save is due at 30 s
            EXPECT_GT(car.loop->counters().lessons, 500u);
            EXPECT_GE(car.loop->counters().saves_blocked, 1u);
        }
        const auto after = snapshot(dir);
        for (const auto& [name, bytes] : before) {
            ASSERT_TRUE(after.count(name)) << name;
            EXPECT_EQ(after.at(name), bytes) << name << (names_taken ? ", names taken" : "");
        }
    }
}

TEST(Safety, AModelWithOtherThresholdsThanTheBuildIsRefused) {
    const std::string dir = temp_dir("other-thresholds");
    {
        Car car("loop", 1e9, 120, {}, dir);
        learn::Params p = config::learner_params();
        p.match_low = 0.5;  // a car that would never ask for help
        brain().steer.reset(p);
        car.run_until(6);
        Host host;
        car.dev->can.inject(host.command({can::ArmRequest::kDisarm}));
        ASSERT_TRUE(car.step().saved);
    }
    HarshCar car("loop", {}, 1e9, dir);
    EXPECT_EQ(car.boot.steer.state, ModelState::kRefused);
    EXPECT_EQ(brain().steer.params().match_low, config::learner_params().match_low);
}

TEST(Safety, APowerCutDuringASaveLeavesAConsistentPair) {
    const std::string dir = temp_dir("power-cut");
    {
        Faults f;
        f.writes_before_crash = 1;
        HarshCar car("loop", f, 1e9, dir);
        car.run_until(65);  // saves at 30 and 60 s; the card dies after one write
    }
    HarshCar car("loop", {}, 1e9, dir);
    EXPECT_EQ(car.boot.steer.state, ModelState::kLoaded);
    EXPECT_EQ(car.boot.throttle.state, ModelState::kLoaded);
    EXPECT_GT(brain().steer.samples(), 0u);
    EXPECT_EQ(brain().steer.samples(), brain().throttle.samples()) << "a mixed pair";
}

// ---- 12: smaller ones ----------------------------------------------------------------------

TEST(Safety, ASteeringThatIsNotANumberStopsTheCar) {
    HarshCar car("loop", {}, 20);
    car.run_until(22);
    ASSERT_EQ(car.last.mode, Mode::kAutoFull);
    ASSERT_GT(car.last.out_throttle, 0.f);
    // Poison the local regressions (an overflow inside RLS): every channel's estimate is NaN.
    const channels::Encoder<channels::Cos2Basis, config::SteerLayout> enc(
        config::SteerLayout(config::kSteerLo, config::kSteerHi));
    const config::Features::Thumb z = brain().features.thumb;
    for (float v = -1; v <= 1; v += 0.05f) {
        const auto u = learn::output_from<config::Scalar, config::kSteerChannels>(enc.encode(v));
        for (const float y : {3e38f, -3e38f, 3e38f}) (void)brain().regression.train(z, y, u);
    }
    ASSERT_TRUE(std::isnan(brain().regression.channel_value(config::kSteerChannels / 2, z)));
    int stopped = 0;
    for (int i = 0; i < 10; ++i) {
        const StepRecord r = car.step();
        if (r.mode != Mode::kAutoFull) continue;
        EXPECT_EQ(r.out_throttle, 0.f);
        EXPECT_TRUE(std::isfinite(r.out_steer));
        stopped += r.out_throttle == 0.f ? 1 : 0;
    }
    EXPECT_GT(stopped, 5);
}

TEST(Safety, ReverseThrottleIsRateLimited) {
    HarshCar car("loop");
    StepRecord prev = car.run_until(3);
    ASSERT_EQ(prev.mode, Mode::kTeach);
    ASSERT_GT(prev.out_throttle, 0.1f);
    car.faults.throttle_stick_us = 1000;  // full reverse
    bool reached = false;
    for (int i = 0; i < 60; ++i) {
        const StepRecord r = car.step();
        const double dt_s = static_cast<double>(r.stamp_ns - prev.stamp_ns) * 1e-9;
        const double away_from_zero = std::max(0.0, static_cast<double>(-r.out_throttle)) -
                                      std::max(0.0, static_cast<double>(-prev.out_throttle));
        EXPECT_LE(away_from_zero, car.settings.throttle_rise_per_s * dt_s + 1e-5) << i;
        EXPECT_LE(r.out_throttle, std::max(0.f, prev.out_throttle));  // towards reverse at once
        reached = reached || r.out_throttle <= -0.99f;
        prev = r;
    }
    EXPECT_TRUE(reached);
}

TEST(Safety, AClockThatJumpsBackIsAFailsafe) {
    // Every timeout is "now minus a stamp": a clock 2 s behind would hide them all for 2 s, so
    // the failsafe holds, re-arming included, until the clock reads as late as it once did.
    HarshCar car("loop");
    ASSERT_EQ(car.run_until(4).mode, Mode::kTeach);
    car.faults.clock_offset_ns = -2 * hal::kNsPerS;
    const StepRecord back = car.step();
    EXPECT_EQ(back.mode, Mode::kFailsafe);
    EXPECT_EQ(back.cause, FailsafeCause::kClockJump);
    EXPECT_TRUE(car.servos_neutral());
    car.faults.mode_switch_us = 1000;  // the person tries to re-arm: low, then teach
    car.run_until(car.dev->sim.now_s() + 0.3);
    car.faults.mode_switch_us.reset();
    while (car.dev->sim.now_s() < 5.8) {
        const StepRecord r = car.step();
        EXPECT_NE(r.mode, Mode::kTeach) << "re-armed with the clock still behind";
        EXPECT_TRUE(car.servos_neutral());
    }
    // Caught up: the switch re-arms as after any failsafe.
    car.run_until(6.5);
    car.faults.mode_switch_us = 1000;
    car.run_until(6.8);
    car.faults.mode_switch_us.reset();
    EXPECT_EQ(car.run_until(7.2).mode, Mode::kTeach);
}

TEST(Safety, BootSetsTheServosNeutralBeforeLoadingTheModels) {
    HarshCar car("loop", {}, 1e9, temp_dir("boot-neutral"), 30, {}, [](HarshBoard::Devices& d) {
        d.sim.set_servo(hal::Channel::kThrottle, hal::PulseUs{1800});  // left by a crash
        d.sim.set_servo(hal::Channel::kSteering, hal::PulseUs{1900});
    });
    EXPECT_TRUE(car.dev->storage.neutral_at_first_read.has_value());
    EXPECT_TRUE(car.dev->storage.neutral_at_first_read.value_or(false));
    EXPECT_TRUE(car.servos_neutral());
}

TEST(Safety, AFailingServoWriteIsAFailsafe) {
    for (const hal::Channel failing : {hal::Channel::kSteering, hal::Channel::kThrottle}) {
        HarshCar car("loop", {}, 20);
        car.run_until(22);
        ASSERT_EQ(car.last.mode, Mode::kAutoFull);
        car.faults.failing_channel = failing;
        const hal::StampNs failed_at = car.dev->sim.now_ns();
        hal::StampNs took = -1;
        for (int i = 0; i < 10 && took < 0; ++i) {
            const StepRecord r = car.step();
            if (r.mode == Mode::kFailsafe) {
                EXPECT_EQ(r.cause, FailsafeCause::kServoFault);
                took = r.stamp_ns - failed_at;
            }
        }
        const int ch = static_cast<int>(hal::index(failing));
        ASSERT_GE(took, 0) << "channel " << ch;
        EXPECT_LE(took, 100 * kMs) << "channel " << ch;
        EXPECT_GT(car.loop->counters().servo_write_failures, 0u);
        // The channel that still works is neutral.
        const hal::Channel other =
            failing == hal::Channel::kSteering ? hal::Channel::kThrottle : hal::Channel::kSteering;
        const solar::host_sim::Simulation& sim = car.dev->sim;
        EXPECT_EQ(sim.servo_pulse(other), sim.servo_calibration(other).from_normalised(0.0))
            << "channel " << ch;
    }
}

TEST(Safety, AConfigurationTheCarCannotDriveWithIsRefusedAtBoot) {
    const std::vector<std::pair<std::string, std::function<void(Settings&)>>> bad{
        {"camera timeout under 1.25 frames",
         [](Settings& s) { s.safety.camera_timeout_ns = 40 * kMs; }},
        {"RC timeout 0", [](Settings& s) { s.safety.rc_timeout_ns = 0; }},
        {"lost timeout 0", [](Settings& s) { s.safety.lost_timeout_ns = 0; }},
        {"full-throttle speed 0", [](Settings& s) { s.max_speed_mps = 0; }},
        {"steering rate 0", [](Settings& s) { s.steer_rate_per_s = 0; }},
        {"stick calibration min > max",
         [](Settings& s) {
             s.rc_steer = {hal::PulseUs{2000}, hal::PulseUs{1500}, hal::PulseUs{1000}};
         }},
        {"two-ways window of 33 frames (the bits are 32)",
         [](Settings& s) { s.ambiguity_window = 33; }},
        {"two ways in more frames than the window",
         [](Settings& s) { s.ambiguity_frames = s.ambiguity_window + 1; }},
        {"two-ways evidence ratio 0", [](Settings& s) { s.ambiguity_ratio = 0; }},
        {"two-ways spread negative", [](Settings& s) { s.ambiguity_spread = -0.1; }},
    };
    for (const auto& [what, tweak] : bad) {
        HarshCar car("loop", {}, 2, temp_dir("bad-config"), 30, tweak);
        EXPECT_FALSE(car.boot.ok()) << what;
        int armed = 0;
        while (car.dev->sim.now_s() < 3) armed += car.step().mode != Mode::kDisarmed ? 1 : 0;
        EXPECT_EQ(armed, 0) << what;
        EXPECT_TRUE(car.servos_neutral()) << what;
    }
    HarshCar fine("loop", {}, 2);
    EXPECT_TRUE(fine.boot.ok()) << fine.boot.refused;
}

TEST(Safety, CanFeedbackDoesNotTrainWhileDisarmedOrInFailsafe) {
    for (const bool failsafe : {false, true}) {
        HarshCar car("loop");
        Host host;
        car.run_until(10);
        host.sync(car);
        if (failsafe) {
            car.dev->sim.set_rc_lost(true);
            car.run_until(car.dev->sim.now_s() + 0.5);
            ASSERT_EQ(car.last.mode, Mode::kFailsafe);
        } else {
            car.dev->can.inject(host.command({can::ArmRequest::kDisarm}));
            ASSERT_EQ(car.step().mode, Mode::kDisarmed);
        }
        const std::vector<float> linkage(brain().steer.raw().begin(), brain().steer.raw().end());
        const std::uint64_t n0 = car.loop->counters().reinforcements;
        for (int i = 0; i < 5; ++i) {
            can::Command c;
            c.feedback = can::Feedback::kBad;
            c.speed_limit_mps = 5;
            car.dev->can.inject(host.command(c));
            EXPECT_EQ(car.step().mode, failsafe ? Mode::kFailsafe : Mode::kDisarmed);
        }
        EXPECT_EQ(car.loop->counters().reinforcements, n0) << "failsafe " << failsafe;
        EXPECT_TRUE(std::equal(linkage.begin(), linkage.end(), brain().steer.raw().begin()))
            << "failsafe " << failsafe;
    }
}

}  // namespace
}  // namespace solar::drive::test

namespace solar::drive::test {
namespace {

Follower g_safety_follower;  // 1.2 MB of tracker: static storage

// Person following by the tracked box under the safety model: it starts only when the person
// teaches, the switch still stops the car at once, and armed straight into auto the box never
// steers (whatever stands in the start box now was not taught).
TEST(Safety, TheTrackedBoxSteersOnlyAfterTeachingAndTheSwitchStillWins) {
    HarshCar car(
        "person", {}, 20, temp_dir("safety-follow"), 30,
        [](Settings& s) {
            s.follow.enabled = true;
            s.follow.start_box = {72, 6, 16, 31};  // where person.json's person stands at first
        },
        {}, &g_safety_follower);
    ASSERT_TRUE(car.boot.ok());
    car.run_until(19);  // teaching
    EXPECT_TRUE(g_safety_follower.started());
    EXPECT_GT(g_safety_follower.lessons(), 100u);
    int followed = 0;
    while (car.dev->sim.now_s() < 30) followed += car.step().followed ? 1 : 0;
    EXPECT_GT(followed, 200);  // handed over at 20 s: the box steers
    // The switch low: neutral on the same step, the follower stopped.
    car.faults.mode_switch_us = 1000;
    const StepRecord low = car.step();
    EXPECT_EQ(low.mode, Mode::kDisarmed);
    EXPECT_FALSE(low.followed);
    car.step();
    EXPECT_TRUE(car.servos_neutral());
    EXPECT_FALSE(g_safety_follower.started());
    // Straight to auto: the car drives by its road learner; the box neither starts nor steers.
    car.faults.mode_switch_us = 2000;
    int in_auto = 0, box = 0;
    while (car.dev->sim.now_s() < 36) {
        const StepRecord r = car.step();
        in_auto += r.mode == Mode::kAutoFull ? 1 : 0;
        box += r.followed || r.follow_trusted ? 1 : 0;
    }
    EXPECT_GT(in_auto, 100);
    EXPECT_EQ(box, 0);
    EXPECT_FALSE(g_safety_follower.started());
}

TEST(Safety, FollowingEnabledWithoutAFollowerRefusesToArm) {
    HarshCar car("person", {}, 20, temp_dir("safety-follow-none"), 30, [](Settings& s) {
        s.follow.enabled = true;
        s.follow.start_box = {72, 6, 16, 31};
    });
    EXPECT_FALSE(car.boot.ok());
    EXPECT_NE(car.boot.refused.find("no Follower"), std::string_view::npos);
}

}  // namespace
}  // namespace solar::drive::test
