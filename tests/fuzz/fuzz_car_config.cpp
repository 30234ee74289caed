// Fuzz target: the car's TOML configuration (/etc/solar/car.toml, linux_car's car_config.cpp)
// as a person might mistype it. Properties: a refused file says where ("fuzz.toml:LINE: KEY:
// what", or the file alone when the TOML itself is broken) and leaves the configuration as it
// was; an accepted one holds only values the car can drive with (sizes, rates, calibrations and
// limits within their documented ranges), and reads the same twice.
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz_check.hpp"
#include "solar/linux_car/car_config.hpp"

namespace {

using solar::linux_car::CarConfig;

bool same(const CarConfig& a, const CarConfig& b) {
    bool cal = true;
    for (std::size_t i = 0; i < a.servo.size(); ++i)
        cal = cal && a.servo[i].cal.min.us == b.servo[i].cal.min.us &&
              a.servo[i].cal.centre.us == b.servo[i].cal.centre.us &&
              a.servo[i].cal.max.us == b.servo[i].cal.max.us &&
              a.servo[i].cal.reverse == b.servo[i].cal.reverse &&
              a.servo[i].pca_channel == b.servo[i].pca_channel;
    const auto same_cal = [](const solar::hal::PulseCalibration& x,
                             const solar::hal::PulseCalibration& y) {
        return x.min.us == y.min.us && x.centre.us == y.centre.us && x.max.us == y.max.us &&
               x.reverse == y.reverse;
    };
    return cal && same_cal(a.rc_steer, b.rc_steer) && same_cal(a.rc_throttle, b.rc_throttle) &&
           a.camera_device.view() == b.camera_device.view() && a.camera_width == b.camera_width &&
           a.camera_height == b.camera_height && a.camera_fps == b.camera_fps &&
           a.camera_format == b.camera_format && a.roi_top_row == b.roi_top_row &&
           a.servo_kind == b.servo_kind && a.servo_rate_hz == b.servo_rate_hz &&
           a.i2c_bus == b.i2c_bus && a.i2c_address == b.i2c_address && a.rc_kind == b.rc_kind &&
           a.gamepad_device.view() == b.gamepad_device.view() &&
           a.rc_mode_channel == b.rc_mode_channel &&
           a.can_interface.view() == b.can_interface.view() &&
           a.heartbeat_required == b.heartbeat_required &&
           a.heartbeat_timeout_ms == b.heartbeat_timeout_ms &&
           a.storage_folder.view() == b.storage_folder.view() &&
           a.watchdog_device.view() == b.watchdog_device.view() &&
           a.watchdog_timeout_s == b.watchdog_timeout_s && a.steer_limit_rad == b.steer_limit_rad &&
           a.max_speed_mps == b.max_speed_mps && a.follow_tracker == b.follow_tracker &&
           a.follow_start_box_px == b.follow_start_box_px &&
           a.follow_lost_distance == b.follow_lost_distance;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    CarConfig cfg = solar::linux_car::kDefaultCar;
    const std::string error = solar::linux_car::parse_car_config(text, "fuzz.toml", cfg);
    if (!error.empty()) {
        SOLAR_FUZZ_REQUIRE(error.rfind("fuzz.toml", 0) == 0, "an error names the file first");
        SOLAR_FUZZ_REQUIRE(same(cfg, solar::linux_car::kDefaultCar),
                           "a refused file changes nothing");
        return 0;
    }
    SOLAR_FUZZ_REQUIRE(cfg.camera_width >= 32 && cfg.camera_width <= 4096 &&
                           cfg.camera_height >= 24 && cfg.camera_height <= 4096 &&
                           cfg.camera_fps >= 5 && cfg.camera_fps <= 120,
                       "a camera the car can use");
    SOLAR_FUZZ_REQUIRE(cfg.roi_top_row >= 0 && cfg.roi_top_row + 16 <= cfg.camera_height,
                       "a road region of at least 16 rows");
    for (const auto& s : cfg.servo)
        SOLAR_FUZZ_REQUIRE(s.cal.valid(), "servo calibrations with min < centre < max");
    SOLAR_FUZZ_REQUIRE(cfg.rc_steer.valid() && cfg.rc_throttle.valid(), "stick calibrations too");
    SOLAR_FUZZ_REQUIRE(cfg.rc_mode_channel >= 2 && cfg.rc_mode_channel <= 7,
                       "the mode switch on a channel that is not a stick");
    SOLAR_FUZZ_REQUIRE(cfg.heartbeat_timeout_ms >= 20 && cfg.heartbeat_timeout_ms <= 250 &&
                           cfg.watchdog_timeout_s >= 1 && cfg.watchdog_timeout_s <= 60,
                       "timeouts within their ranges");
    SOLAR_FUZZ_REQUIRE(std::isfinite(cfg.steer_limit_rad) && cfg.steer_limit_rad > 0 &&
                           std::isfinite(cfg.max_speed_mps) && cfg.max_speed_mps > 0 &&
                           std::isfinite(cfg.follow_lost_distance) && cfg.follow_lost_distance > 0,
                       "finite, positive limits");
    for (const float v : cfg.follow_start_box_px)
        SOLAR_FUZZ_REQUIRE(std::isfinite(v) && v >= 0, "a start box in pixels");
    CarConfig twice = solar::linux_car::kDefaultCar;
    SOLAR_FUZZ_REQUIRE(
        solar::linux_car::parse_car_config(text, "fuzz.toml", twice).empty() && same(cfg, twice),
        "the same file reads the same");
    return 0;
}
