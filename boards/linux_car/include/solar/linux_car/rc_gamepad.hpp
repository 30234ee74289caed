// The person's transmitter as a USB or Bluetooth gamepad through evdev (/dev/input/eventN):
// two axes as the sticks, three buttons or an axis as the mode switch, a dead band, and the
// signal lost when the device goes away (it is reopened).
#pragma once

#include <linux/input.h>

#include <array>
#include <cstdint>
#include <string_view>

#include "solar/hal/interfaces.hpp"

namespace solar::linux_car {

struct GamepadMapping {
    int steer_axis = ABS_X;       // left stick, left-right
    bool steer_invert = true;     // evdev: right is positive; the drive: +1 is full left
    int throttle_axis = ABS_Y;    // left stick, up-down
    bool throttle_invert = true;  // evdev: down is positive; the drive: +1 is full forward
    double dead_band = 0.05;      // of the half range, around the centre
    // The mode switch: a press of the first, second or third button sets it low (disarmed),
    // middle (teach) or high (auto); or, with mode_axis >= 0, that axis in thirds.
    std::array<int, 3> mode_buttons{BTN_SOUTH, BTN_NORTH, BTN_WEST};  // A, X, Y on an Xbox pad
    int mode_axis = -1;
    std::size_t mode_channel = 2;
    // Silence for this long counts as a lost signal; 0 (the default) never does: evdev reports
    // only changes, and hands off the sticks while the car drives itself is silence too.
    hal::StampNs silence_timeout_ns = 0;
};

// Axis ranges as the device reports them (EVIOCGABS).
struct AxisRange {
    int min = -32768, max = 32767;
};

// input_event frames to pulses (pure: tested from recorded streams). Changes take effect at
// SYN_REPORT; after SYN_DROPPED everything up to the next SYN_REPORT is discarded and the
// owner resynchronises with set_axis / set_button.
class GamepadDecoder {
public:
    explicit GamepadDecoder(const GamepadMapping& m) noexcept : m_(m) {}
    void set_range(int axis, AxisRange r) noexcept;
    // Returns true when a frame completed (SYN_REPORT); `needs_resync` after a SYN_DROPPED.
    bool feed(const input_event& e) noexcept;
    void set_axis(int axis, int value) noexcept;  // applied at once (a resync)
    [[nodiscard]] bool needs_resync() const noexcept { return resync_; }
    void resynced() noexcept { resync_ = false; }
    // Steering, throttle and the mode switch as RC pulses (1000..2000 us, 1500 centre).
    [[nodiscard]] std::array<hal::PulseUs, hal::kRcChannels> pulses() const noexcept;
    [[nodiscard]] double steer() const noexcept {
        return axis_value(m_.steer_axis, m_.steer_invert);
    }
    [[nodiscard]] double throttle() const noexcept {
        return axis_value(m_.throttle_axis, m_.throttle_invert);
    }
    [[nodiscard]] int mode_position() const noexcept;  // 0 low, 1 middle, 2 high

private:
    static constexpr int kAxes = ABS_CNT;
    [[nodiscard]] double axis_value(int axis, bool invert) const noexcept;
    GamepadMapping m_;
    std::array<AxisRange, kAxes> range_{};
    std::array<int, kAxes> value_{}, pending_{};
    std::array<bool, kAxes> changed_{};
    int mode_ = 0, pending_mode_ = -1;
    bool dropping_ = false, resync_ = false;
};

class RcGamepad {
public:
    RcGamepad(std::string_view device, const GamepadMapping& m) noexcept;
    ~RcGamepad();
    RcGamepad(const RcGamepad&) = delete;
    RcGamepad& operator=(const RcGamepad&) = delete;

    // Opens the device (kIoError if it is not there, kInvalidArgument if it has not the axes).
    hal::Status open() noexcept;
    // Reads every event waiting; invalid while the device is gone (reopened every 0.5 s).
    [[nodiscard]] hal::RcSample latest() noexcept;
    [[nodiscard]] std::size_t mode_channel() const noexcept { return m_.mode_channel; }
    [[nodiscard]] bool connected() const noexcept { return fd_ >= 0; }
    [[nodiscard]] std::uint32_t disconnects() const noexcept { return disconnects_; }
    [[nodiscard]] const GamepadDecoder& decoder() const noexcept { return dec_; }

private:
    void resync() noexcept;
    void close_device() noexcept;
    std::array<char, 256> path_{};
    GamepadMapping m_;
    GamepadDecoder dec_;
    int fd_ = -1;
    hal::StampNs last_event_ns_ = 0, last_open_try_ns_ = 0;
    std::uint32_t disconnects_ = 0;
};
static_assert(hal::RcInput<RcGamepad>);

// RC receiver pulses that arrive over CAN from an RC bridge (the drive's DBC, RC_BRIDGE_A/B):
// the drive loop decodes the frames and feeds them here (hal::RcFedByCan).
class RcCanBridge {
public:
    explicit RcCanBridge(std::size_t mode_channel) noexcept : mode_channel_(mode_channel) {}
    void feed(const hal::RcSample& s) noexcept { last_ = s; }
    [[nodiscard]] hal::RcSample latest() noexcept { return last_; }
    [[nodiscard]] std::size_t mode_channel() const noexcept { return mode_channel_; }

private:
    std::size_t mode_channel_;
    hal::RcSample last_{};  // invalid until the bridge speaks
};
static_assert(hal::RcFedByCan<RcCanBridge>);

}  // namespace solar::linux_car
