// A register-level model of the NXP PCA9685 (datasheet rev. 4): MODE1 with SLEEP, AI and
// RESTART, PRE_SCALE writable only while asleep, LEDn_ON/OFF counts, auto-increment. The
// pulse on an output is computed from the registers the way the chip would drive it.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <span>

#include "solar/hal/types.hpp"

namespace solar::linux_car::test {

class Pca9685Model {
public:
    static constexpr double kOscHz = 25e6;
    Pca9685Model() { reg_[0x00] = 0x11, reg_[0x01] = 0x04, reg_[0xFE] = 0x1E; }  // power-on
    // A chip that stayed powered while the program died: asleep, with a previous run's pulse
    // still in output `ch`'s registers (RESTART resumes it).
    void leave_pulse(int ch, int off_counts) noexcept {
        const std::size_t b = 0x06 + 4 * static_cast<std::size_t>(ch);
        reg_[b] = reg_[b + 1] = 0;
        reg_[b + 2] = static_cast<std::uint8_t>(off_counts & 0xFF);
        reg_[b + 3] = static_cast<std::uint8_t>((off_counts >> 8) & 0x0F);
        reg_[0xFE] = 121;                                           // 50 Hz
        reg_[0x00] = static_cast<std::uint8_t>(reg_[0x00] | 0x80);  // RESTART pending
    }

    hal::Status write(std::span<const std::uint8_t> bytes) noexcept {
        ++transactions;
        if (fail_writes) return hal::Status::kIoError;
        if (bytes.empty()) return hal::Status::kInvalidArgument;
        std::uint8_t r = bytes[0];
        for (std::size_t i = 1; i < bytes.size(); ++i) {
            store(r, bytes[i]);
            if (reg_[0x00] & 0x20) r = next(r);  // auto-increment
        }
        return hal::Status::kOk;
    }
    hal::Status read(std::uint8_t r, std::span<std::uint8_t> out) noexcept {
        for (auto& b : out) {
            b = reg_[r];
            if (reg_[0x00] & 0x20) r = next(r);
        }
        return hal::Status::kOk;
    }

    [[nodiscard]] bool asleep() const noexcept { return (reg_[0x00] & 0x10) != 0; }
    [[nodiscard]] int prescale() const noexcept { return reg_[0xFE]; }
    [[nodiscard]] double rate_hz() const noexcept { return kOscHz / (4096.0 * (prescale() + 1)); }
    // The pulse width output `ch` drives, in microseconds (0 when asleep or fully off).
    [[nodiscard]] double pulse_us(int ch) const noexcept {
        if (asleep()) return 0;
        const std::size_t b = 0x06 + 4 * static_cast<std::size_t>(ch);
        const int on = reg_[b] | ((reg_[b + 1] & 0x0F) << 8);
        const int off = reg_[b + 2] | ((reg_[b + 3] & 0x0F) << 8);
        if (reg_[b + 3] & 0x10) return 0;  // full off
        const int counts = off >= on ? off - on : 4096 - on + off;
        return counts * 1e6 / (4096.0 * rate_hz());
    }
    [[nodiscard]] std::uint8_t reg(std::uint8_t r) const noexcept { return reg_[r]; }

    int transactions = 0;
    int prescale_writes_ignored = 0;     // written while awake: the chip blocks them
    int restarts_before_oscillator = 0;  // RESTART sooner than 500 us after waking
    int restarts = 0;
    std::array<double, 16> pulse_at_restart_us{};  // what each output drove as it ran again
    bool fail_writes = false;

private:
    static std::uint8_t next(std::uint8_t r) noexcept {
        return r == 0xFF ? 0x00 : static_cast<std::uint8_t>(r + 1);
    }
    void store(std::uint8_t r, std::uint8_t v) noexcept {
        using Clock = std::chrono::steady_clock;
        if (r == 0xFE) {
            if (!asleep()) {
                ++prescale_writes_ignored;
                return;
            }
            reg_[r] = v < 3 ? 3 : v;
            return;
        }
        if (r == 0x00) {
            const bool was_asleep = asleep();
            if (was_asleep && !(v & 0x10)) woke_ = Clock::now();
            if ((v & 0x80) && !(v & 0x10)) {
                ++restarts;
                if (Clock::now() - woke_ < std::chrono::microseconds(500))
                    ++restarts_before_oscillator;
                v = static_cast<std::uint8_t>(v & ~0x80);  // RESTART clears itself
                reg_[r] = v;
                for (int ch = 0; ch < 16; ++ch)
                    pulse_at_restart_us[static_cast<std::size_t>(ch)] = pulse_us(ch);
                return;
            }
            reg_[r] = v;
            return;
        }
        reg_[r] = v;
    }
    std::array<std::uint8_t, 256> reg_{};
    std::chrono::steady_clock::time_point woke_{};
};

}  // namespace solar::linux_car::test
