// The linux_car board: the HAL made real on the car computer. Servo and RC kinds are chosen by
// the car's config at start-up (ServoAny, RcAny: a switch, no virtual call); everything else
// is one type. Devices are constructed in place from a CarConfig, then opened.
#pragma once

#include <optional>

#include "solar/linux_car/camera_v4l2.hpp"
#include "solar/linux_car/can_socket.hpp"
#include "solar/linux_car/car_config.hpp"
#include "solar/linux_car/rc_gamepad.hpp"
#include "solar/linux_car/servo_pca9685.hpp"
#include "solar/linux_car/servo_sysfs_pwm.hpp"
#include "solar/posix/clock_monotonic.hpp"
#include "solar/posix/storage_file.hpp"
#include "solar/posix/watchdog_linux.hpp"

namespace solar::linux_car {

[[nodiscard]] inline std::array<hal::PulseCalibration, hal::kServoChannels> calibrations(
    const CarConfig& c) noexcept {
    return {c.servo[0].cal, c.servo[1].cal};
}

// The servo outputs the config names: sysfs PWM or a PCA9685.
class ServoAny {
public:
    explicit ServoAny(const CarConfig& c) noexcept
        : kind_(c.servo_kind),
          sysfs_(c.sysfs_pwm_root.view(), {c.servo[0].pwm, c.servo[1].pwm}, calibrations(c),
                 c.servo_rate_hz),
          pca_(i2c_, {c.servo[0].pca_channel, c.servo[1].pca_channel}, calibrations(c),
               c.servo_rate_hz, c.pca9685_oscillator_hz),
          bus_(c.i2c_bus),
          address_(c.i2c_address) {}
    hal::Status open() noexcept {
        if (kind_ == ServoKind::kSysfsPwm) return sysfs_.open();
        if (i2c_.open(bus_, address_) != hal::Status::kOk) return hal::Status::kIoError;
        return pca_.open();
    }
    hal::Status write(hal::Channel c, hal::PulseUs p) noexcept {
        return kind_ == ServoKind::kSysfsPwm ? sysfs_.write(c, p) : pca_.write(c, p);
    }
    [[nodiscard]] const hal::PulseCalibration& calibration(hal::Channel c) const noexcept {
        return kind_ == ServoKind::kSysfsPwm ? sysfs_.calibration(c) : pca_.calibration(c);
    }
    [[nodiscard]] int update_rate_hz() const noexcept { return sysfs_.update_rate_hz(); }
    [[nodiscard]] hal::PulseUs last_written(hal::Channel c) const noexcept {
        return kind_ == ServoKind::kSysfsPwm ? sysfs_.last_written(c) : pca_.last_written(c);
    }
    [[nodiscard]] ServoKind kind() const noexcept { return kind_; }
    [[nodiscard]] std::string_view error() const noexcept {
        return kind_ == ServoKind::kSysfsPwm ? sysfs_.error() : std::string_view("PCA9685 on i2c");
    }

private:
    ServoKind kind_;
    I2cDev i2c_;
    ServoSysfsPwm sysfs_;
    ServoPca9685<I2cDev> pca_;
    int bus_, address_;
};
static_assert(hal::ServoOutput<ServoAny>);

// The RC input the config names: a gamepad, or pulses from an RC bridge on the CAN bus.
class RcAny {
public:
    explicit RcAny(const CarConfig& c) noexcept
        : kind_(c.rc_kind),
          pad_(c.gamepad_device.view(), gamepad_of(c)),
          bridge_(c.rc_mode_channel) {}
    hal::Status open() noexcept {
        return kind_ == RcKind::kGamepad ? pad_.open() : hal::Status::kOk;
    }
    [[nodiscard]] hal::RcSample latest() noexcept {
        return kind_ == RcKind::kGamepad ? pad_.latest() : bridge_.latest();
    }
    [[nodiscard]] std::size_t mode_channel() const noexcept {
        return kind_ == RcKind::kGamepad ? pad_.mode_channel() : bridge_.mode_channel();
    }
    // From the drive loop's decoded RC_BRIDGE frames; ignored when the RC is a gamepad.
    void feed(const hal::RcSample& s) noexcept {
        if (kind_ == RcKind::kCanBridge) bridge_.feed(s);
    }
    [[nodiscard]] RcKind kind() const noexcept { return kind_; }
    [[nodiscard]] const RcGamepad& gamepad() const noexcept { return pad_; }

private:
    static GamepadMapping gamepad_of(const CarConfig& c) noexcept {
        GamepadMapping m = c.gamepad;
        m.mode_channel = c.rc_mode_channel;
        return m;
    }
    RcKind kind_;
    RcGamepad pad_;
    RcCanBridge bridge_;
};
static_assert(hal::RcFedByCan<RcAny>);

struct LinuxCarBoard {
    using Camera = CameraV4l2;
    using Servo = ServoAny;
    using Rc = RcAny;
    using Can = CanSocket;
    using Clock = posix::ClockMonotonic;
    using Storage = posix::StorageFile;
    using Watchdog = posix::WatchdogLinux;

    struct Devices {
        explicit Devices(const CarConfig& c) noexcept
            : camera(c.camera_device.view(),
                     CameraConfig{c.camera_width, c.camera_height, c.camera_format, c.camera_fps}),
              servo(c),
              rc(c),
              can(c.can_interface.view()),
              storage(c.storage_folder.view()),
              watchdog(c.watchdog_device.view(), c.watchdog_timeout_s * hal::kNsPerS) {}
        Camera camera;
        Servo servo;
        Rc rc;
        Can can;
        Clock clock;
        Storage storage;
        Watchdog watchdog;
    };
};
static_assert(hal::Board<LinuxCarBoard>);

}  // namespace solar::linux_car
