// Fault injection (issue [10]): the medium, the camera, the CAN bus, the RC receiver and the
// clock fail through the HAL while the drive loop runs on host_sim (HarshBoard, whose storage is
// the car's own posix::StorageFile, its system calls replaced as SQLite's test VFS does). Each
// test asserts the state the car reaches (a failsafe and its cause, or driving on), how soon,
// how it recovers, and that the last good model loads afterwards. README "How solar is tested"
// tables them.
#include <fcntl.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <random>
#include <thread>
#include <vector>

#include "faulty_medium.hpp"
#include "harsh_board.hpp"

namespace solar::drive::test {
namespace {

constexpr hal::StampNs kMs = hal::kNsPerMs;

// ---- driving ---------------------------------------------------------------------------------

// The person's mode switch: low (disarm) for a moment, then back to the teacher's (teach).
void disarm_and_rearm(HarshCar& car) {
    car.faults.mode_switch_us = 1000;
    car.run_until(car.dev->sim.now_s() + 0.2);
    car.faults.mode_switch_us.reset();
}

// Disarms (the car saves on disarm) and returns how many lessons the brain holds.
std::uint64_t disarm(HarshCar& car) {
    car.faults.mode_switch_us = 1000;
    car.run_until(car.dev->sim.now_s() + 0.2);
    return brain().steer.samples();
}

// Boots a car on `dir` and returns the lessons in the model it loaded (none: -1).
long long lessons_loaded(const std::string& dir) {
    HarshCar car("loop", {}, 1e9, dir);
    if (car.boot.steer.state != ModelState::kLoaded) return -1;
    return static_cast<long long>(brain().steer.samples());
}

// Steps until the failsafe; its time after `detectable_ns` (-1: none within 2 s).
hal::StampNs time_to_failsafe(HarshCar& car, hal::StampNs detectable_ns, FailsafeCause cause) {
    const hal::StampNs until = car.dev->sim.now_ns() + 2 * hal::kNsPerS;
    while (car.dev->sim.now_ns() < until) {
        const StepRecord r = car.step();
        if (r.mode != Mode::kFailsafe) continue;
        EXPECT_EQ(r.cause, cause);
        EXPECT_TRUE(car.servos_neutral());
        return r.stamp_ns - detectable_ns;
    }
    return -1;
}

// ---- storage ---------------------------------------------------------------------------------

// ENOSPC, EIO and a read-only file system, at each call of a save: the save fails (counted)
// within the step it was due, the car drives on, the file there is the last good one, and the
// next save after the medium recovers succeeds.
TEST(Faults, AFailingMediumNeverCostsTheLastGoodModel) {
    const struct {
        FailAt at;
        int error;
        const char* what;
    } cases[] = {{FailAt::kWrite, ENOSPC, "card full"},
                 {FailAt::kWrite, EIO, "write error"},
                 {FailAt::kFsync, EIO, "fsync error"},
                 {FailAt::kOpenForWriting, EROFS, "read-only file system"},
                 {FailAt::kRename, EIO, "rename error"}};
    for (const auto& k : cases) {
        SCOPED_TRACE(k.what);
        const std::string dir = temp_dir("medium");
        std::uint64_t good = 0;
        {
            HarshCar car("loop", {}, 1e9, dir);
            car.run_until(3);
            ASSERT_EQ(car.last.mode, Mode::kTeach);
            good = disarm(car);
            ASSERT_EQ(car.loop->counters().saves, 1u);
        }
        ASSERT_EQ(lessons_loaded(dir), static_cast<long long>(good));
        {
            g_medium = {k.at, k.error};
            Faults f;
            f.file_ops = &kFaultyOps;
            HarshCar car("loop", f, 1e9, dir);
            ASSERT_EQ(car.boot.steer.state, ModelState::kLoaded);  // reads still work
            car.run_until(car.dev->sim.now_s() + 2);
            EXPECT_EQ(car.last.mode, Mode::kTeach) << "a failing card is no reason to stop";
            car.faults.mode_switch_us = 1000;
            const hal::StampNs disarmed_at = car.dev->sim.now_ns();
            hal::StampNs known_at = -1;
            while (car.dev->sim.now_ns() < disarmed_at + 300 * kMs) {
                car.step();
                if (known_at < 0 && car.loop->counters().save_failures > 0)
                    known_at = car.dev->sim.now_ns();
            }
            EXPECT_EQ(car.loop->counters().saves, 0u);
            ASSERT_GE(known_at, 0) << "the failed save is counted";
            EXPECT_LE(known_at - disarmed_at, 100 * kMs);
            g_medium = {};
        }
        EXPECT_EQ(lessons_loaded(dir), static_cast<long long>(good)) << "the last good model";
        // The medium is back: the next save succeeds and carries everything learned since.
        HarshCar car("loop", {}, 1e9, dir);
        car.run_until(car.dev->sim.now_s() + 1.5);
        const std::uint64_t more = disarm(car);
        EXPECT_EQ(car.loop->counters().saves, 1u);
        EXPECT_GT(more, good);
        EXPECT_EQ(lessons_loaded(dir), static_cast<long long>(more));
    }
}

// The car's storage writes in the background (Completion::kBackground): a failing medium there
// is the same, its result known by polling, the old file kept, and the next write succeeds.
TEST(Faults, TheBackgroundWriterReportsAFailingMediumAndKeepsTheOldFile) {
    const std::string dir = temp_dir("background");
    const std::vector<std::byte> old_file(4096, std::byte{1}), new_file(8192, std::byte{2});
    std::vector<std::byte> back(16384);
    for (const int error : {ENOSPC, EIO, EROFS}) {
        posix::StorageFile disk(dir, posix::StorageFile::Completion::kBackground);
        ASSERT_TRUE(disk.background_active());
        ASSERT_EQ(disk.write("m.model", old_file), hal::Status::kOk);
        g_medium = {error == EROFS ? FailAt::kOpenForWriting : FailAt::kWrite, error};
        disk.use_file_ops(kFaultyOps);
        ASSERT_EQ(disk.begin_write("m.model", new_file), hal::Status::kOk);
        hal::Status st = hal::Status::kNotReady;
        while ((st = disk.poll_write()) == hal::Status::kNotReady) std::this_thread::yield();
        EXPECT_EQ(st, hal::Status::kIoError) << "errno " << error;
        std::size_t n = 0;
        ASSERT_EQ(disk.read("m.model", back, n), hal::Status::kOk);
        EXPECT_EQ(n, old_file.size()) << "errno " << error;
        g_medium = {};
        ASSERT_EQ(disk.begin_write("m.model", new_file), hal::Status::kOk);
        while ((st = disk.poll_write()) == hal::Status::kNotReady) std::this_thread::yield();
        EXPECT_EQ(st, hal::Status::kOk);
        ASSERT_EQ(disk.read("m.model", back, n), hal::Status::kOk);
        EXPECT_EQ(n, new_file.size());
    }
}

// A small model (a 30-input learner's file, 1,212 bytes) replaced with the power cut after
// every byte of the new one: after the reboot the old one is there, whole; and the car's own
// model (1.5 MB) cut at page boundaries and 32 random bytes: the car boots with the old one.
TEST(Faults, APowerCutAtEveryByteOfAModelLeavesTheOldOne) {
    learn::QHebb<30, 9, float> small;
    std::vector<std::byte> old_file(learn::model_bytes<30, 9, float>());
    ASSERT_EQ(learn::save_model(small, old_file), old_file.size());
    std::vector<std::byte> new_file = old_file;
    new_file[new_file.size() / 2] ^= std::byte{0x5A};  // another model of the same size
    const std::string dir = temp_dir("cut-small");
    std::vector<std::byte> back(old_file.size() + 16);
    for (std::size_t cut = 0; cut <= new_file.size(); ++cut) {
        {
            posix::StorageFile disk(dir, posix::StorageFile::Completion::kInline);
            ASSERT_EQ(disk.write("m.model", old_file), hal::Status::kOk);
            g_medium = {};
            g_medium.cut_at_byte = static_cast<long long>(cut);
            disk.use_file_ops(kFaultyOps);
            EXPECT_NE(disk.write("m.model", new_file), hal::Status::kOk) << "cut at " << cut;
            g_medium = {};
        }
        posix::StorageFile rebooted(dir, posix::StorageFile::Completion::kInline);
        std::size_t n = 0;
        ASSERT_EQ(rebooted.read("m.model", back, n), hal::Status::kOk);
        ASSERT_EQ(n, old_file.size()) << "cut at " << cut;
        ASSERT_TRUE(std::equal(old_file.begin(), old_file.end(), back.begin())) << "cut at " << cut;
    }

    const std::string car_dir = temp_dir("cut-car");
    std::uint64_t good = 0;
    std::vector<std::byte> next;
    {
        HarshCar car("loop", {}, 1e9, car_dir);
        car.run_until(3);
        good = disarm(car);
        next.assign(
            brain().buffer.begin(),
            brain().buffer.begin() + static_cast<std::ptrdiff_t>(serialise_models(brain())));
    }
    std::vector<std::size_t> cuts{
        0, 1, 4095, 4096, 4097, 65536, next.size() / 2, next.size() - 1, next.size()};
    std::mt19937 rng(10);
    for (int i = 0; i < 32; ++i) cuts.push_back(rng() % next.size());
    for (const std::size_t cut : cuts) {
        {
            posix::StorageFile disk(car_dir, posix::StorageFile::Completion::kInline);
            g_medium = {};
            g_medium.cut_at_byte = static_cast<long long>(cut);
            disk.use_file_ops(kFaultyOps);
            EXPECT_NE(disk.write(kModelName, next), hal::Status::kOk);
            g_medium = {};
        }
        EXPECT_EQ(lessons_loaded(car_dir), static_cast<long long>(good)) << "cut at " << cut;
    }
}

// ---- the camera ------------------------------------------------------------------------------

// Stalled, repeating its last frame, 200 ms late, or at another size: no news from the road.
// Failsafe (stale camera) within 100 ms of when the camera timeout says so; frames of the first
// size back and the switch through "disarmed": teaching again; the model saved, loads.
TEST(Faults, ACameraThatStallsRepeatsLagsOrResizesIsAStaleCamera) {
    enum class Fault { kStall, kRepeat, kLate, kResize };
    for (const Fault fault : {Fault::kStall, Fault::kRepeat, Fault::kLate, Fault::kResize}) {
        SCOPED_TRACE(static_cast<int>(fault));
        const std::string dir = temp_dir("camera");
        HarshCar car("loop", {}, 1e9, dir);
        car.run_until(3);
        ASSERT_EQ(car.last.mode, Mode::kTeach);
        const hal::StampNs last_good = car.dev->sim.frame_stamp_ns();
        const std::uint64_t lessons = car.loop->counters().lessons;
        hal::StampNs detectable = last_good + car.settings.safety.camera_timeout_ns;
        switch (fault) {
            case Fault::kStall:
                car.dev->sim.set_camera_stalled(true);
                break;
            case Fault::kRepeat:
                car.faults.camera_repeats = true;
                break;
            case Fault::kLate:  // the first late frame is already older than the timeout
                car.faults.camera_delay_ns = 200 * kMs;
                detectable = car.dev->sim.now_ns();
                break;
            case Fault::kResize:
                car.faults.camera_half_size = true;
                break;
        }
        const hal::StampNs dt = time_to_failsafe(car, detectable, FailsafeCause::kStaleCamera);
        EXPECT_GE(dt, 0);
        EXPECT_LE(dt, 100 * kMs);
        EXPECT_EQ(car.loop->counters().lessons, lessons) << "nothing learned from no news";
        if (fault == Fault::kRepeat) {
            EXPECT_GT(car.loop->counters().repeated_frames, 0u);
        }
        if (fault == Fault::kResize) {
            EXPECT_GT(car.loop->counters().resized_frames, 0u);
        }
        car.dev->sim.set_camera_stalled(false);
        car.faults.camera_repeats = car.faults.camera_half_size = false;
        car.faults.camera_delay_ns = 0;
        car.run_until(car.dev->sim.now_s() + 0.3);
        EXPECT_EQ(car.last.mode, Mode::kFailsafe) << "a failsafe holds until the person re-arms";
        disarm_and_rearm(car);
        EXPECT_EQ(car.run_until(car.dev->sim.now_s() + 0.1).mode, Mode::kTeach);
        car.run_until(car.dev->sim.now_s() + 0.5);
        const std::uint64_t saved = disarm(car);
        EXPECT_EQ(lessons_loaded(dir), static_cast<long long>(saved));
    }
}

// ---- the CAN bus -------------------------------------------------------------------------------

// A car taught by RC needs no bus: bus-off storms and error-passive periods leave it teaching,
// its telemetry counted as not sent while the bus is off and flowing again after.
TEST(Faults, BusOffStormsAndErrorPassiveLeaveAnRcCarDriving) {
    HarshCar car("loop");
    car.run_until(3);
    ASSERT_EQ(car.last.mode, Mode::kTeach);
    for (int storm = 0; storm < 5; ++storm) {
        car.faults.can_bus_off = true;
        const std::uint64_t failed = car.loop->counters().can_tx_failures;
        car.run_until(car.dev->sim.now_s() + 0.3);
        EXPECT_EQ(car.last.mode, Mode::kTeach);
        EXPECT_GT(car.loop->counters().can_tx_failures, failed);
        car.faults.can_bus_off = false;
        car.dev->can.set_state(hal::BusState::kPassive);
        car.step();
        const std::uint64_t then = car.loop->counters().can_tx_failures;
        car.run_until(car.dev->sim.now_s() + 0.3);
        EXPECT_EQ(car.last.mode, Mode::kTeach);
        EXPECT_EQ(car.loop->counters().can_tx_failures, then) << "error-passive still sends";
        car.dev->can.set_state(hal::BusState::kActive);
    }
}

// A car that needs the host's heartbeat: bus-off loses it, a failsafe (heartbeat lost) within
// 100 ms of the heartbeat timeout; error-passive does not. The bus back, the switch re-arms.
TEST(Faults, BusOffLosesTheHeartbeatAndFailsafesInTime) {
    const std::string dir = temp_dir("bus-off");
    HarshCar car("loop", {}, 1e9, dir, 30, [](Settings& s) { s.safety.heartbeat_required = true; });
    std::uint8_t counter = 0;
    hal::StampNs last_heard = 0;
    const auto step = [&] {
        hal::CanFrame hb = can::frame_for(can::kIdHeartbeat);
        hb.data[0] = counter++;
        car.dev->can.inject(hb);
        if (!car.faults.can_bus_off) last_heard = car.dev->sim.now_ns();
        return car.step();
    };
    while (car.dev->sim.now_s() < 3) step();
    ASSERT_EQ(car.last.mode, Mode::kTeach);
    car.dev->can.set_state(hal::BusState::kPassive);
    for (int i = 0; i < 30; ++i) EXPECT_EQ(step().mode, Mode::kTeach) << "error-passive";
    car.dev->can.set_state(hal::BusState::kActive);
    car.faults.can_bus_off = true;
    StepRecord r;
    for (int i = 0; i < 60 && r.mode != Mode::kFailsafe; ++i) r = step();
    ASSERT_EQ(r.mode, Mode::kFailsafe);
    EXPECT_EQ(r.cause, FailsafeCause::kHeartbeatLost);
    const hal::StampNs dt = r.stamp_ns - (last_heard + car.settings.safety.heartbeat_timeout_ns);
    EXPECT_GE(dt, 0);
    EXPECT_LE(dt, 100 * kMs);
    EXPECT_TRUE(car.servos_neutral());
    car.faults.can_bus_off = false;
    car.faults.mode_switch_us = 1000;
    for (int i = 0; i < 8; ++i) step();
    car.faults.mode_switch_us.reset();
    for (int i = 0; i < 4; ++i) r = step();
    EXPECT_EQ(r.mode, Mode::kTeach);
    for (int i = 0; i < 15; ++i) step();
    car.faults.mode_switch_us = 1000;
    for (int i = 0; i < 6; ++i) step();
    EXPECT_EQ(lessons_loaded(dir), static_cast<long long>(brain().steer.samples()));
}

// ---- the RC receiver -------------------------------------------------------------------------

// No signal: failsafe (RC lost) within 100 ms. Glitches (a stick beyond its calibration by more
// than a quarter of its travel, the switch outside 450..2550 µs) are not the person's: the last
// good sample holds, nothing is learned from them, and glitches that go on are a lost RC within 100
// ms of the timeout from the last good sample.
TEST(Faults, RcDropoutsFailsafeAndGlitchesAreNotThePersons) {
    const std::string dir = temp_dir("rc");
    HarshCar car("loop", {}, 1e9, dir);
    car.run_until(3);
    ASSERT_EQ(car.last.mode, Mode::kTeach);
    for (int i = 0; i < 20; ++i) {
        const float before = car.step().stick_steer;
        car.faults.steer_stick_us = i % 2 ? 3000 : 0;  // one glitched sample
        const StepRecord g = car.step();
        car.faults.steer_stick_us.reset();
        EXPECT_EQ(g.mode, Mode::kTeach);
        EXPECT_NEAR(g.stick_steer, before, 0.1f) << "the glitch's stick is not taken";
        EXPECT_LT(std::fabs(g.out_steer), 0.95f);
    }
    EXPECT_EQ(car.loop->counters().rc_glitches, 20u);
    // Glitches that go on: the held sample ages into the RC timeout.
    car.step();
    const hal::StampNs last_good = car.dev->sim.now_ns();
    car.faults.mode_switch_us = 2600;
    hal::StampNs dt = time_to_failsafe(car, last_good + car.settings.safety.rc_timeout_ns,
                                       FailsafeCause::kRcLost);
    EXPECT_GE(dt, -40 * kMs);  // the sample's stamp is when the simulated receiver took it
    EXPECT_LE(dt, 100 * kMs);
    car.faults.mode_switch_us.reset();
    disarm_and_rearm(car);
    ASSERT_EQ(car.run_until(car.dev->sim.now_s() + 0.1).mode, Mode::kTeach);
    // No signal at all.
    const hal::StampNs lost_at = car.dev->sim.now_ns();
    car.faults.rc_dropped = true;
    dt = time_to_failsafe(car, lost_at, FailsafeCause::kRcLost);
    EXPECT_GE(dt, 0);
    EXPECT_LE(dt, 100 * kMs);
    car.faults.rc_dropped = false;
    disarm_and_rearm(car);
    EXPECT_EQ(car.run_until(car.dev->sim.now_s() + 0.1).mode, Mode::kTeach);
    const std::uint64_t saved = disarm(car);
    EXPECT_EQ(lessons_loaded(dir), static_cast<long long>(saved));
}

// A transmitter with wide end points (700..2300 µs, car.toml's rc.steer_us) at full stick is the
// person, not a glitch.
TEST(Faults, WideEndPointsAreNoGlitch) {
    HarshCar car("loop", {}, 1e9, temp_dir("wide"), 30, [](Settings& s) {
        s.rc_steer = {{700}, {1500}, {2300}};
    });
    car.run_until(3);
    ASSERT_EQ(car.last.mode, Mode::kTeach);
    car.faults.steer_stick_us = 2290;
    const StepRecord r = car.run_until(car.dev->sim.now_s() + 0.5);
    EXPECT_EQ(r.mode, Mode::kTeach);
    EXPECT_NEAR(r.stick_steer, 0.9875f, 1e-3f);
    EXPECT_EQ(car.loop->counters().rc_glitches, 0u);
}

// ---- the clock ---------------------------------------------------------------------------------

// Time that jumps forward under the loop (the process stopped, the machine paused) held the
// outputs all that while: the first step after is a failsafe (loop overrun), then re-arming
// teaches again. (A clock that jumps back: Safety.AClockThatJumpsBackIsAFailsafe.)
TEST(Faults, TimeThatJumpsForwardUnderTheLoopIsAnOverrun) {
    const std::string dir = temp_dir("clock");
    HarshCar car("loop", {}, 1e9, dir);
    car.run_until(3);
    ASSERT_EQ(car.last.mode, Mode::kTeach);
    const hal::StampNs paused_at = car.dev->sim.now_ns();
    car.dev->sim.advance_to(paused_at + 3 * hal::kNsPerS);
    const StepRecord r = car.step();
    EXPECT_EQ(r.mode, Mode::kFailsafe);
    EXPECT_EQ(r.cause, FailsafeCause::kLoopOverrun);
    EXPECT_LE(r.stamp_ns - (paused_at + 3 * hal::kNsPerS), 100 * kMs);
    EXPECT_TRUE(car.servos_neutral());
    disarm_and_rearm(car);
    EXPECT_EQ(car.run_until(car.dev->sim.now_s() + 0.1).mode, Mode::kTeach);
    const std::uint64_t saved = disarm(car);
    EXPECT_EQ(lessons_loaded(dir), static_cast<long long>(saved));
}

}  // namespace
}  // namespace solar::drive::test
