// Steering servo and ESC on the kernel's PWM class (/sys/class/pwm/pwmchipN/pwmM): exported,
// configured (period, polarity, duty, enable) at open, one pwrite of duty_cycle per write.
#pragma once

#include <array>
#include <string_view>

#include "solar/hal/interfaces.hpp"

namespace solar::linux_car {

struct PwmOutput {
    int chip = 0;     // pwmchipN
    int channel = 0;  // pwmM
};

class ServoSysfsPwm {
public:
    // `root` is /sys/class/pwm on a car; tests point it at a temporary tree.
    ServoSysfsPwm(std::string_view root, const std::array<PwmOutput, hal::kServoChannels>& outputs,
                  const std::array<hal::PulseCalibration, hal::kServoChannels>& calibration,
                  int rate_hz) noexcept;
    // Neutral on both channels, then the files are closed (the outputs stay enabled at neutral:
    // an ESC that loses its pulse may do anything).
    ~ServoSysfsPwm();
    ServoSysfsPwm(const ServoSysfsPwm&) = delete;
    ServoSysfsPwm& operator=(const ServoSysfsPwm&) = delete;

    // Exports and configures both outputs, neutral first. kIoError names what failed (error()).
    hal::Status open() noexcept;
    // Clamped to the channel's calibration; kIoError if the device refused it.
    hal::Status write(hal::Channel c, hal::PulseUs p) noexcept;
    [[nodiscard]] const hal::PulseCalibration& calibration(hal::Channel c) const noexcept {
        return cal_[hal::index(c)];
    }
    [[nodiscard]] int update_rate_hz() const noexcept { return rate_hz_; }
    [[nodiscard]] hal::PulseUs last_written(hal::Channel c) const noexcept {
        return last_[hal::index(c)];
    }
    [[nodiscard]] std::string_view error() const noexcept { return error_.data(); }

private:
    using Root = std::array<char, 256>;
    using Dir = std::array<char, 320>;
    using Path = std::array<char, 512>;
    hal::Status setup(std::size_t i) noexcept;
    void fail(const char* what, const Path& path) noexcept;

    Root root_{};
    std::array<PwmOutput, hal::kServoChannels> out_{};
    std::array<hal::PulseCalibration, hal::kServoChannels> cal_{};
    int rate_hz_ = 50;
    std::array<int, hal::kServoChannels> duty_fd_{-1, -1};
    std::array<hal::PulseUs, hal::kServoChannels> last_{};
    std::array<char, 640> error_{};
};

}  // namespace solar::linux_car
