// Drive modes and the safety rules: disarmed -> teach / auto (steer, full) <-> override, and
// failsafe on a stale camera, lost RC, a missing heartbeat or a loop overrun. Pure logic:
// time and inputs are arguments, so every rule is testable to the nanosecond.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <string_view>

#include "drive/can_protocol.hpp"
#include "solar/hal/types.hpp"

namespace solar::drive {

enum class Mode : std::uint8_t {
    kDisarmed = 0,
    kTeach = 1,
    kAutoSteer = 2,
    kAutoFull = 3,
    kOverride = 4,
    kFailsafe = 5
};
enum class FailsafeCause : std::uint8_t {
    kNone = 0,
    kStaleCamera = 1,
    kRcLost = 2,
    kHeartbeatLost = 3,
    kLoopOverrun = 4,
    kServoFault = 5
};

[[nodiscard]] constexpr std::string_view to_string(Mode m) noexcept {
    switch (m) {
        case Mode::kDisarmed:
            return "disarmed";
        case Mode::kTeach:
            return "teach";
        case Mode::kAutoSteer:
            return "auto_steer";
        case Mode::kAutoFull:
            return "auto_full";
        case Mode::kOverride:
            return "override";
        case Mode::kFailsafe:
            return "failsafe";
    }
    return "unknown";
}

struct SafetyConfig {
    hal::StampNs frame_period_ns = 33'333'333;
    int max_missing_frames = 3;                        // more missing than this: stale camera
    hal::StampNs rc_timeout_ns = 100 * hal::kNsPerMs;  // no fresh RC sample for this long: lost
    hal::StampNs camera_timeout_ns = 150 * hal::kNsPerMs;
    hal::StampNs heartbeat_timeout_ns = 0;             // 0: no CAN heartbeat required
    bool heartbeat_required = false;
    hal::StampNs loop_budget_ns = 50 * hal::kNsPerMs;  // a step longer than this is an overrun
    double stick_dead_band = 0.08;                     // normalised stick travel
    hal::StampNs override_release_ns = 300 * hal::kNsPerMs;  // sticks centred this long: hand back
};

// The RC mode switch: low = disarmed, middle = teach, high = auto.
enum class SwitchPosition : std::uint8_t { kLow, kMiddle, kHigh };
[[nodiscard]] constexpr SwitchPosition switch_position(hal::PulseUs p) noexcept {
    return p.us < 1300 ? SwitchPosition::kLow
                       : (p.us > 1700 ? SwitchPosition::kHigh : SwitchPosition::kMiddle);
}

struct Inputs {
    hal::StampNs now_ns = 0;
    double stick_steer = 0;     // person's steering stick, -1..1
    double stick_throttle = 0;  // person's throttle stick, -1..1 (> 0 forward)
    SwitchPosition mode_switch = SwitchPosition::kLow;
    bool rc_valid = false;
    hal::StampNs rc_stamp_ns = 0;
    hal::StampNs frame_stamp_ns = 0;           // the latest camera frame
    std::optional<can::Command> command;       // a CAN command that passed the receiver
    std::optional<hal::StampNs> heartbeat_ns;  // when a heartbeat arrived this step
    hal::StampNs last_step_ns = 0;             // how long the previous loop step took
};

// Who commands what in the current mode.
struct Authority {
    bool person_steers = false;
    bool person_throttles = false;
    bool learner_steers = false;
    bool learner_throttles = false;
    bool lesson = false;  // this frame is a training pair (teach with throttle, override)
    bool neutral = true;  // outputs neutral: steering centred, throttle zero
};

class ModeMachine {
public:
    explicit ModeMachine(SafetyConfig cfg = {}) noexcept : cfg_(cfg) {}

    Mode step(const Inputs& in) noexcept {
        if (in.heartbeat_ns) last_heartbeat_ns_ = *in.heartbeat_ns;
        if (!started_) {
            started_ = true;
            last_heartbeat_ns_ = in.now_ns;  // the heartbeat clock starts at boot
        }
        cause_ = failsafe_cause(in);
        if (cause_ != FailsafeCause::kNone || mode_ == Mode::kFailsafe) {
            // The switch is watched here too, so leaving failsafe needs a real move.
            last_switch_ = in.mode_switch;
            started_switch_ = true;
        }
        if (cause_ != FailsafeCause::kNone) {
            if (mode_ != Mode::kDisarmed) mode_ = Mode::kFailsafe;
            switch_seen_low_ = false;  // re-arming needs a deliberate move through "disarmed"
            return mode_;
        }
        if (mode_ == Mode::kFailsafe) {
            // Causes cleared: stay neutral until the person disarms (switch low or CAN disarm).
            if (in.mode_switch == SwitchPosition::kLow || disarm_requested(in))
                mode_ = Mode::kDisarmed;
            if (in.mode_switch == SwitchPosition::kLow) switch_seen_low_ = true;
            return mode_;
        }
        apply_switch(in);
        apply_command(in);
        apply_override(in);
        return mode_;
    }

    [[nodiscard]] Mode mode() const noexcept { return mode_; }
    [[nodiscard]] FailsafeCause cause() const noexcept { return cause_; }
    [[nodiscard]] bool armed() const noexcept {
        return mode_ != Mode::kDisarmed && mode_ != Mode::kFailsafe;
    }

    [[nodiscard]] Authority authority(const Inputs& in) const noexcept {
        Authority a;
        switch (mode_) {
            case Mode::kTeach:
                a = {true, true, false, false, in.stick_throttle > cfg_.stick_dead_band, false};
                break;
            case Mode::kOverride:
                a = {true, true, false, false, true, false};
                break;
            case Mode::kAutoSteer:
                a = {false, true, true, false, false, false};
                break;
            case Mode::kAutoFull:
                a = {false, false, true, true, false, false};
                break;
            case Mode::kDisarmed:
            case Mode::kFailsafe:
                break;
        }
        return a;
    }

private:
    [[nodiscard]] FailsafeCause failsafe_cause(const Inputs& in) const noexcept {
        const hal::StampNs stale_after = (cfg_.max_missing_frames + 1) * cfg_.frame_period_ns;
        if (in.now_ns - in.frame_stamp_ns > stale_after) return FailsafeCause::kStaleCamera;
        if (!in.rc_valid || in.now_ns - in.rc_stamp_ns > cfg_.rc_timeout_ns)
            return FailsafeCause::kRcLost;
        if (cfg_.heartbeat_timeout_ns > 0 &&
            in.now_ns - last_heartbeat_ns_ > cfg_.heartbeat_timeout_ns)
            return FailsafeCause::kHeartbeatLost;
        if (in.last_step_ns > cfg_.loop_budget_ns) return FailsafeCause::kLoopOverrun;
        return FailsafeCause::kNone;
    }
    [[nodiscard]] static bool disarm_requested(const Inputs& in) noexcept {
        return in.command && (in.command->arm == can::ArmRequest::kDisarm ||
                              in.command->mode == can::ModeRequest::kDisarmed);
    }
    void apply_switch(const Inputs& in) noexcept {
        if (in.mode_switch == last_switch_ && started_switch_) return;
        started_switch_ = true;
        last_switch_ = in.mode_switch;
        switch (in.mode_switch) {
            case SwitchPosition::kLow:
                mode_ = Mode::kDisarmed;
                switch_seen_low_ = true;
                break;
            case SwitchPosition::kMiddle:
                if (switch_seen_low_) mode_ = Mode::kTeach;
                break;
            case SwitchPosition::kHigh:
                if (switch_seen_low_) mode_ = auto_mode_;
                break;
        }
    }
    void apply_command(const Inputs& in) noexcept {
        if (!in.command) return;
        const can::Command& c = *in.command;
        if (disarm_requested(in)) {
            mode_ = Mode::kDisarmed;
            return;
        }
        if (c.mode == can::ModeRequest::kAutoSteer) auto_mode_ = Mode::kAutoSteer;
        if (c.mode == can::ModeRequest::kAutoFull) auto_mode_ = Mode::kAutoFull;
        const bool arm = c.arm == can::ArmRequest::kArm || armed();
        if (!arm) return;
        if (c.mode == can::ModeRequest::kTeach)
            mode_ = Mode::kTeach;
        else if (c.mode == can::ModeRequest::kAutoSteer || c.mode == can::ModeRequest::kAutoFull)
            mode_ = auto_mode_;
        else if (c.arm == can::ArmRequest::kArm && mode_ == Mode::kDisarmed)
            mode_ = Mode::kTeach;
    }
    void apply_override(const Inputs& in) noexcept {
        const bool sticks =
            std::abs(in.stick_steer) > cfg_.stick_dead_band ||
            (auto_mode_ == Mode::kAutoFull && std::abs(in.stick_throttle) > cfg_.stick_dead_band);
        if (mode_ == Mode::kAutoSteer || mode_ == Mode::kAutoFull) {
            if (sticks) {
                resume_ = mode_;
                mode_ = Mode::kOverride;  // at once: the person always wins
                centred_since_ns_ = -1;
            }
        } else if (mode_ == Mode::kOverride) {
            if (sticks) {
                centred_since_ns_ = -1;
            } else {
                if (centred_since_ns_ < 0) centred_since_ns_ = in.now_ns;
                if (in.now_ns - centred_since_ns_ >= cfg_.override_release_ns) mode_ = resume_;
            }
        }
    }

    SafetyConfig cfg_;
    Mode mode_ = Mode::kDisarmed;  // the car boots disarmed
    Mode auto_mode_ = Mode::kAutoFull;
    Mode resume_ = Mode::kAutoFull;
    FailsafeCause cause_ = FailsafeCause::kNone;
    SwitchPosition last_switch_ = SwitchPosition::kLow;
    bool started_switch_ = false;
    bool switch_seen_low_ = false;  // arming by switch needs it to have been at "disarmed"
    bool started_ = false;
    hal::StampNs last_heartbeat_ns_ = 0;
    hal::StampNs centred_since_ns_ = -1;
};

}  // namespace solar::drive
