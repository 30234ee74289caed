// Steering servo and ESC on a PCA9685 16-channel PWM board over I2C (/dev/i2c-N), as DonkeyCar
// builds use: prescale for the rate (set while asleep), the restart sequence, and per channel
// on/off counts of the 4,096-step period.
#pragma once

#include <array>
#include <concepts>
#include <cstdint>
#include <span>
#include <string_view>

#include "solar/hal/interfaces.hpp"

namespace solar::linux_car {

// Register writes and reads of one I2C device: `write` sends [register, data...] in one
// transaction (the PCA9685 auto-increments the register), `read` the registers from `reg` on.
template <class T>
concept I2cDevice = requires(T t, std::span<const std::uint8_t> bytes, std::uint8_t reg,
                             std::span<std::uint8_t> out) {
    { t.write(bytes) }
    noexcept->std::same_as<hal::Status>;
    { t.read(reg, out) }
    noexcept->std::same_as<hal::Status>;
};

// /dev/i2c-N with the slave address set (I2C_SLAVE), plain read()/write().
class I2cDev {
public:
    I2cDev() noexcept = default;
    ~I2cDev();
    I2cDev(const I2cDev&) = delete;
    I2cDev& operator=(const I2cDev&) = delete;
    hal::Status open(int bus, int address) noexcept;
    hal::Status write(std::span<const std::uint8_t> bytes) noexcept;
    hal::Status read(std::uint8_t reg, std::span<std::uint8_t> out) noexcept;

private:
    int fd_ = -1;
};

namespace pca9685 {
inline constexpr std::uint8_t kMode1 = 0x00, kMode2 = 0x01, kLed0OnL = 0x06, kPreScale = 0xFE;
inline constexpr std::uint8_t kRestart = 0x80, kAutoIncrement = 0x20, kSleep = 0x10,
                              kAllCall = 0x01;
inline constexpr std::uint8_t kOutDrv = 0x04;  // MODE2: totem-pole outputs (servo boards)
inline constexpr double kOscillatorHz = 25e6;  // the internal oscillator's nominal rate
// The prescale for a rate, as the datasheet gives it: round(osc / (4096 rate)) - 1, 3..255.
[[nodiscard]] constexpr int prescale_for(double rate_hz, double osc_hz = kOscillatorHz) noexcept {
    const double v = osc_hz / (4096.0 * rate_hz) - 1.0;
    const int p = static_cast<int>(v + 0.5);
    return p < 3 ? 3 : (p > 255 ? 255 : p);
}
}  // namespace pca9685

template <I2cDevice Dev>
class ServoPca9685 {
public:
    // `channels`: the board's output (0..15) for steering and for throttle. `osc_hz` may be
    // calibrated per board (the internal oscillator is 25 MHz +- a few per cent).
    ServoPca9685(Dev& dev, const std::array<int, hal::kServoChannels>& channels,
                 const std::array<hal::PulseCalibration, hal::kServoChannels>& calibration,
                 int rate_hz, double osc_hz = pca9685::kOscillatorHz) noexcept
        : dev_(dev), ch_(channels), cal_(calibration), rate_hz_(rate_hz), osc_hz_(osc_hz) {}
    // Neutral on both channels on the way out.
    ~ServoPca9685() {
        if (!open_) return;
        for (std::size_t i = 0; i < ch_.size(); ++i)
            (void)write(static_cast<hal::Channel>(i), cal_[i].centre);
    }
    ServoPca9685(const ServoPca9685&) = delete;
    ServoPca9685& operator=(const ServoPca9685&) = delete;

    // Sleep, prescale, neutral counts on both channels (still asleep: RESTART would otherwise
    // resume whatever pulse a previous run left in the LED registers), wake, 500 us for the
    // oscillator, restart with auto-increment.
    hal::Status open() noexcept {
        using namespace pca9685;
        if (rate_hz_ < 24 || rate_hz_ > 1526) return hal::Status::kInvalidArgument;
        for (const int c : ch_)
            if (c < 0 || c > 15) return hal::Status::kInvalidArgument;
        if (ch_[0] == ch_[1]) return hal::Status::kInvalidArgument;
        std::array<std::uint8_t, 1> mode1{};
        if (dev_.read(kMode1, mode1) != hal::Status::kOk) return hal::Status::kIoError;
        const auto old = static_cast<std::uint8_t>(mode1[0] & ~kRestart);
        const auto asleep = static_cast<std::uint8_t>((old & ~kAllCall) | kSleep | kAutoIncrement);
        const auto awake = static_cast<std::uint8_t>(asleep & ~kSleep);
        const auto pre = static_cast<std::uint8_t>(prescale_for(rate_hz_, osc_hz_));
        if (put({kMode1, asleep}) != hal::Status::kOk || put({kPreScale, pre}) != hal::Status::kOk)
            return hal::Status::kIoError;
        period_us_ = 1e6 * 4096.0 * (pre + 1) / osc_hz_;
        open_ = true;
        const auto fail = [this] {
            open_ = false;
            return hal::Status::kIoError;
        };
        for (std::size_t i = 0; i < ch_.size(); ++i)
            if (write(static_cast<hal::Channel>(i), cal_[i].centre) != hal::Status::kOk)
                return fail();
        if (put({kMode2, kOutDrv}) != hal::Status::kOk || put({kMode1, awake}) != hal::Status::kOk)
            return fail();
        wait_oscillator();
        if (put({kMode1, static_cast<std::uint8_t>(awake | kRestart)}) != hal::Status::kOk)
            return fail();
        return hal::Status::kOk;
    }

    // Clamped to the calibration; the pulse starts at count 0 and ends at its count.
    hal::Status write(hal::Channel c, hal::PulseUs p) noexcept {
        const std::size_t i = hal::index(c);
        if (i >= ch_.size()) return hal::Status::kInvalidArgument;
        if (!open_) return hal::Status::kIoError;
        const hal::PulseUs clamped = cal_[i].clamp(p);
        const int off = counts(clamped);
        const auto reg = static_cast<std::uint8_t>(pca9685::kLed0OnL + 4 * ch_[i]);
        const std::array<std::uint8_t, 5> bytes{reg, 0, 0, static_cast<std::uint8_t>(off & 0xFF),
                                                static_cast<std::uint8_t>((off >> 8) & 0x0F)};
        if (dev_.write(bytes) != hal::Status::kOk) return hal::Status::kIoError;
        last_[i] = clamped;
        return hal::Status::kOk;
    }
    [[nodiscard]] const hal::PulseCalibration& calibration(hal::Channel c) const noexcept {
        return cal_[hal::index(c)];
    }
    [[nodiscard]] int update_rate_hz() const noexcept { return rate_hz_; }
    [[nodiscard]] hal::PulseUs last_written(hal::Channel c) const noexcept {
        return last_[hal::index(c)];
    }
    // The counts (of 4,096 per period) that give `p` at the configured rate.
    [[nodiscard]] int counts(hal::PulseUs p) const noexcept {
        const double c = p.us / period_us_ * 4096.0 + 0.5;
        return c < 0 ? 0 : (c > 4095 ? 4095 : static_cast<int>(c));
    }

private:
    hal::Status put(std::array<std::uint8_t, 2> bytes) noexcept { return dev_.write(bytes); }
    static void wait_oscillator() noexcept;

    Dev& dev_;
    std::array<int, hal::kServoChannels> ch_;
    std::array<hal::PulseCalibration, hal::kServoChannels> cal_;
    int rate_hz_;
    double osc_hz_;
    double period_us_ = 20000;
    bool open_ = false;
    std::array<hal::PulseUs, hal::kServoChannels> last_{};
};

// The datasheet's 500 us between waking the oscillator and setting RESTART.
void sleep_for_pca9685_oscillator() noexcept;
template <I2cDevice Dev>
void ServoPca9685<Dev>::wait_oscillator() noexcept {
    sleep_for_pca9685_oscillator();
}

}  // namespace solar::linux_car
