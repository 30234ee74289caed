// What differs per car: device paths, servo outputs and calibration, RC kind and mapping, CAN,
// storage and watchdog, as constexpr defaults (kDefaultCar) overridden by a TOML file a person
// edits (/etc/solar/car.toml). Every error names the file, the line and the key.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "solar/hal/types.hpp"
#include "solar/linux_car/rc_gamepad.hpp"
#include "solar/linux_car/servo_sysfs_pwm.hpp"

namespace solar::linux_car {

// A short text held by value (constexpr-friendly, no heap).
template <std::size_t N>
struct Text {
    std::array<char, N> chars{};
    constexpr Text() = default;
    constexpr Text(std::string_view s) noexcept {  // NOLINT: implicit on purpose
        for (std::size_t i = 0; i < s.size() && i + 1 < N; ++i) chars[i] = s[i];
    }
    [[nodiscard]] constexpr std::string_view view() const noexcept {
        std::size_t n = 0;
        while (n < N && chars[n] != '\0') ++n;
        return {chars.data(), n};
    }
    [[nodiscard]] const char* c_str() const noexcept { return chars.data(); }
    [[nodiscard]] constexpr bool empty() const noexcept { return chars[0] == '\0'; }
};

enum class ServoKind : std::uint8_t { kSysfsPwm, kPca9685 };
enum class RcKind : std::uint8_t { kGamepad, kCanBridge };

struct ServoChannelConfig {
    PwmOutput pwm{};      // sysfs: pwmchipN/pwmM
    int pca_channel = 0;  // pca9685: output 0..15
    hal::PulseCalibration cal{};
};

struct CarConfig {
    // camera
    Text<128> camera_device{"/dev/video0"};
    int camera_width = 320, camera_height = 240, camera_fps = 30;
    hal::PixelFormat camera_format = hal::PixelFormat::kYuyv;
    int roi_top_row = 100;  // first image row of the road region
    // servos
    ServoKind servo_kind = ServoKind::kSysfsPwm;
    int servo_rate_hz = 50;
    Text<128> sysfs_pwm_root{"/sys/class/pwm"};
    int i2c_bus = 1, i2c_address = 0x40;
    double pca9685_oscillator_hz = 25e6;
    std::array<ServoChannelConfig, hal::kServoChannels> servo{{{{0, 0}, 0, {}}, {{0, 1}, 1, {}}}};
    // RC
    RcKind rc_kind = RcKind::kGamepad;
    Text<128> gamepad_device{"/dev/input/event0"};
    GamepadMapping gamepad{};
    std::size_t rc_mode_channel = 2;
    // The transmitter's sticks as an RC bridge reports them (a gamepad's are always 1000..2000).
    hal::PulseCalibration rc_steer{}, rc_throttle{};
    // CAN ("" = the car has no bus: the socket never opens, nothing arrives, and its telemetry
    // sends are counted as failed). The host's heartbeat: always required, and how far apart.
    Text<16> can_interface{"can0"};
    bool heartbeat_required = false;
    int heartbeat_timeout_ms = 250;
    // storage and watchdog ("" = no hardware watchdog)
    Text<128> storage_folder{"/var/lib/solar"};
    Text<128> watchdog_device{"/dev/watchdog"};
    int watchdog_timeout_s = 2;
    // driving
    double steer_limit_rad = 0.4, max_speed_mps = 3.0;
    // person following by a tracked box (apps/drive/follow.hpp): off unless [follow] says so;
    // the box, in camera pixels [x, y, w, h], is where the person stands when the car is armed.
    bool follow_tracker = false;
    std::array<float, 4> follow_start_box_px{0, 0, 0, 0};
    double follow_lost_distance = 0.3;
};

inline constexpr CarConfig kDefaultCar{};

// Overrides `cfg` from the TOML file at `path`. Empty result: fine; otherwise the error,
// "FILE:LINE: KEY: what" (unknown keys and sections are errors). Runs at start-up (allocates).
[[nodiscard]] std::string load_car_config(const std::string& path, CarConfig& cfg);
// The same from text (`name` stands for the file in messages).
[[nodiscard]] std::string parse_car_config(std::string_view text, const std::string& name,
                                           CarConfig& cfg);

}  // namespace solar::linux_car
