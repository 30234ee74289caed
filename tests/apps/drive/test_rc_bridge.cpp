// RC over CAN: an RC bridge's RC_BRIDGE_A/B frames reach the loop, which hands each whole sample
// to an RC input fed by CAN (linux_car's RcCanBridge): the switch arms and teaches through the
// bus, and a bridge that falls silent or reports no signal is a lost RC.
#include <gtest/gtest.h>

#include <memory>
#include <optional>
#include <span>
#include <string_view>

#include "drive/drive_loop.hpp"
#include "solar/hal/fakes/can_loopback.hpp"
#include "solar/hal/fakes/fake_camera.hpp"
#include "solar/hal/fakes/fake_clock.hpp"
#include "solar/hal/fakes/fake_servo.hpp"
#include "solar/hal/fakes/fake_watchdog.hpp"
#include "solar/linux_car/rc_gamepad.hpp"

namespace solar::drive::test {
namespace {

// A camera that can say it is gone (as CameraV4l2 does after a device error or an unplug).
struct UnpluggableCamera : hal::FakeCamera<160, 120> {
    bool gone = false;
    [[nodiscard]] bool streaming() const noexcept { return !gone; }
    [[nodiscard]] std::optional<hal::Frame> wait_latest(hal::StampNs deadline_ns) noexcept {
        if (gone) return std::nullopt;
        return FakeCamera::wait_latest(deadline_ns);
    }
};

// Storage that notes whether both servos were neutral when a save began (and has no files).
struct WitnessStorage {
    const hal::FakeServo* servo = nullptr;
    std::optional<bool> neutral_at_save;
    hal::Status write(std::string_view, std::span<const std::byte>) noexcept {
        return hal::Status::kOk;
    }
    hal::Status begin_write(std::string_view, std::span<const std::byte>) noexcept {
        neutral_at_save = servo->last(hal::Channel::kSteering) ==
                              servo->calibration(hal::Channel::kSteering).centre &&
                          servo->last(hal::Channel::kThrottle) ==
                              servo->calibration(hal::Channel::kThrottle).centre;
        return hal::Status::kOk;
    }
    hal::Status poll_write() noexcept { return hal::Status::kOk; }
    hal::Status read(std::string_view, std::span<std::byte>, std::size_t&) noexcept {
        return hal::Status::kNotFound;
    }
    hal::Status remove(std::string_view) noexcept { return hal::Status::kNotFound; }
    hal::Status rename(std::string_view, std::string_view) noexcept {
        return hal::Status::kNotFound;
    }
};

struct BridgeBoard {
    using Camera = UnpluggableCamera;
    using Servo = hal::FakeServo;
    using Rc = linux_car::RcCanBridge;
    using Can = hal::CanLoopback<64>;
    using Clock = hal::FakeClock;
    using Storage = WitnessStorage;
    using Watchdog = hal::FakeWatchdog<hal::FakeClock>;
    struct Devices {
        Camera camera;
        Servo servo;
        Rc rc{2};
        Can can;
        Clock clock{hal::kNsPerS};
        Storage storage{&servo, std::nullopt};
        Watchdog watchdog{clock, 200 * hal::kNsPerMs};
    };
};
static_assert(hal::Board<BridgeBoard>);

struct Rig {
    std::unique_ptr<Brain> brain = std::make_unique<Brain>();
    BridgeBoard::Devices dev;
    std::unique_ptr<DriveLoop<BridgeBoard>> loop;
    std::uint8_t counter = 0;
    Rig() {
        for (std::size_t i = 0; i < dev.camera.pixels().size(); ++i)
            dev.camera.pixels()[i] = static_cast<std::uint8_t>((i * 37) % 251);
        Settings s;
        s.roi_top_row = 40;
        loop = std::make_unique<DriveLoop<BridgeBoard>>(dev, *brain, s);
        EXPECT_TRUE(loop->boot().ok());
    }
    // One camera period; the bridge sends both frames unless `silent`.
    StepRecord step(int switch_us, int steer_us, bool silent = false, bool valid = true) {
        dev.clock.advance(33 * hal::kNsPerMs);
        dev.camera.publish(dev.clock.now_ns());
        if (!silent) {
            can::RcBridge rc;
            rc.pulse[0].us = steer_us;
            rc.pulse[1].us = 1650;  // a little throttle: teaching needs the car to move
            rc.pulse[2].us = switch_us;
            rc.valid = valid;
            rc.counter = counter++;
            for (const hal::CanFrame& f : can::pack(rc)) dev.can.inject(f);
        }
        return loop->step();
    }
};

TEST(RcCanBridge, TheBridgesSwitchArmsAndItsSticksTeach) {
    Rig r;
    for (int i = 0; i < 5; ++i) EXPECT_EQ(r.step(1000, 1500).mode, Mode::kDisarmed);
    StepRecord last;
    int lessons = 0;
    for (int i = 0; i < 30; ++i) {
        last = r.step(1500, 1800);  // teach, steering left
        lessons += last.lesson ? 1 : 0;
    }
    EXPECT_EQ(last.mode, Mode::kTeach);
    EXPECT_GT(lessons, 25);
    EXPECT_NEAR(last.stick_steer, 0.6, 0.01);
    EXPECT_GT(last.out_steer, 0.5f);  // the person's stick, through the bus, to the servo
    // 35 A and 35 B frames; the first B is not yet in sequence (its counter has no predecessor).
    EXPECT_EQ(r.loop->counters().rc_bridge_frames, 69u);
}

TEST(RcCanBridge, ASilentBridgeOrOneWithoutSignalIsALostRc) {
    for (const bool silent : {true, false}) {
        Rig r;
        for (int i = 0; i < 5; ++i) r.step(1000, 1500);
        for (int i = 0; i < 10; ++i) r.step(1500, 1500);
        ASSERT_EQ(r.step(1500, 1500).mode, Mode::kTeach);
        StepRecord last;
        int steps = 0;
        do {
            last = r.step(1500, 1500, silent, /*valid=*/false);
            ++steps;
        } while (last.mode != Mode::kFailsafe && steps < 20);
        EXPECT_EQ(last.mode, Mode::kFailsafe) << (silent ? "silent" : "no signal");
        EXPECT_EQ(last.cause, FailsafeCause::kRcLost);
        // Silent: within the RC timeout (100 ms, 3 steps of 33 ms, and one more); no signal: at
        // once.
        EXPECT_LE(steps, silent ? 4 : 1);
    }
}

// Stopping the program (SIGTERM on the car): the car stops first, then the model is saved.
TEST(Shutdown, TheOutputsAreNeutralBeforeTheSaveBegins) {
    Rig r;
    for (int i = 0; i < 5; ++i) r.step(1000, 1500);
    StepRecord last;
    for (int i = 0; i < 20; ++i) last = r.step(1500, 1900);  // teaching, steering hard left
    ASSERT_GT(last.out_steer, 0.5f);
    ASSERT_GT(last.out_throttle, 0.1f);
    EXPECT_TRUE(r.loop->shutdown(r.dev.clock.now_ns()));
    ASSERT_TRUE(r.dev.storage.neutral_at_save.has_value());
    EXPECT_TRUE(*r.dev.storage.neutral_at_save);
}

TEST(CameraGone, ACameraThatReportsItsFailureIsStaleAtOnceNotAfterTheTimeout) {
    Rig r;
    for (int i = 0; i < 5; ++i) r.step(1000, 1500);
    for (int i = 0; i < 10; ++i) r.step(1500, 1500);
    ASSERT_EQ(r.step(1500, 1500).mode, Mode::kTeach);
    r.dev.camera.gone = true;  // unplugged
    const StepRecord s = r.step(1500, 1500);
    EXPECT_EQ(s.mode, Mode::kFailsafe);  // 33 ms after the last frame, not 150
    EXPECT_EQ(s.cause, FailsafeCause::kStaleCamera);
    EXPECT_TRUE(r.dev.servo.last(hal::Channel::kThrottle) ==
                r.dev.servo.calibration(hal::Channel::kThrottle).centre);
}

}  // namespace
}  // namespace solar::drive::test
