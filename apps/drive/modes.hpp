// Drive modes and the safety rules: disarmed -> teach / auto (steer, full) <-> override, and
// failsafe on a stale camera, lost RC, a missing heartbeat, a loop overrun, a failed servo
// write, a learner lost in auto or a clock that went back. Pure logic: time and inputs are
// arguments, so every rule is testable to the nanosecond (apps/drive/README.md tables them).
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
    kServoFault = 5,
    kLowConfidence = 6,  // in auto, the learner did not recognise the view for lost_timeout_ns
    kClockJump = 7       // the clock read earlier than at the previous step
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
    hal::StampNs camera_timeout_ns = 150 * hal::kNsPerMs;  // no new frame this long: stale
    hal::StampNs rc_timeout_ns = 100 * hal::kNsPerMs;      // no fresh RC sample for this long: lost
    // The host's heartbeats may be this far apart. They are required while the car is armed
    // by a CAN command (and to accept one), or always when `heartbeat_required`.
    hal::StampNs heartbeat_timeout_ns = 250 * hal::kNsPerMs;
    bool heartbeat_required = false;
    hal::StampNs loop_budget_ns = 50 * hal::kNsPerMs;  // a step longer than this is an overrun
    double stick_dead_band = 0.08;                     // normalised stick travel
    hal::StampNs override_release_ns = 300 * hal::kNsPerMs;  // sticks centred this long: hand back
    // Lost (Inputs::lost_for_ns) this long while the learner steers: failsafe. Low coherence
    // alone (two known hypotheses, as at a fork without a route prior) only slows and asks.
    hal::StampNs lost_timeout_ns = hal::kNsPerS;

    // The defaults for a camera of this frame period: the camera timeout is 150 ms, or 2.5
    // frame periods if that is longer (one dropped frame is not yet a dead camera).
    [[nodiscard]] static constexpr SafetyConfig for_frame_period(hal::StampNs period_ns) noexcept {
        SafetyConfig c;
        c.frame_period_ns = period_ns;
        const hal::StampNs periods = period_ns * 5 / 2;
        if (periods > c.camera_timeout_ns) c.camera_timeout_ns = periods;
        return c;
    }

    // Why the configuration cannot be driven with (empty: it can).
    [[nodiscard]] constexpr std::string_view error() const noexcept {
        if (frame_period_ns <= 0) return "the frame period must be positive";
        if (camera_timeout_ns < frame_period_ns + frame_period_ns / 4)
            return "the camera timeout must be at least 1.25 frame periods";
        // The safety model's bounds (apps/drive/README.md) hold for stricter values only.
        if (rc_timeout_ns <= 0 || rc_timeout_ns > 100 * hal::kNsPerMs)
            return "the RC timeout must be in (0, 100 ms]";
        if (heartbeat_timeout_ns <= 0 || heartbeat_timeout_ns > 250 * hal::kNsPerMs)
            return "the heartbeat timeout must be in (0, 250 ms]";
        if (loop_budget_ns <= 0 || loop_budget_ns > 50 * hal::kNsPerMs)
            return "the loop budget must be in (0, 50 ms]";
        if (lost_timeout_ns <= 0 || lost_timeout_ns > hal::kNsPerS)
            return "the lost timeout must be in (0, 1 s]";
        if (camera_timeout_ns > for_frame_period(frame_period_ns).camera_timeout_ns)
            return "the camera timeout must be at most 150 ms or 2.5 frame periods";
        if (override_release_ns < 300 * hal::kNsPerMs)
            return "the override hand-back must be at least 300 ms";
        if (!(stick_dead_band > 0 && stick_dead_band < 1)) return "the dead band must be in (0, 1)";
        return {};
    }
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
    hal::StampNs frame_stamp_ns = 0;  // the latest camera frame
    bool camera_gone = false;         // the camera reported a device error or unplug: stale at once
    std::optional<can::Command> command;       // the last CAN command that passed the receiver
    bool can_disarm = false;                   // any frame this step carried a disarm
    std::optional<hal::StampNs> heartbeat_ns;  // when a heartbeat arrived this step
    hal::StampNs last_step_ns = 0;             // how long the previous loop step took
    bool servo_fault = false;                  // a servo write failed in the previous step
    hal::StampNs lost_for_ns = 0;  // how long the learner has not recognised the view (0: it does)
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

// The switch is a level, read every step: low is disarmed whatever CAN says; middle teaches and
// high drives (in the flavour the host chose), but only after it was seen low since boot or the
// last failsafe. The host may disarm at any time (which holds until the switch goes low or the
// host arms again); it may arm only inside what the switch allows and while its heartbeats come.
class ModeMachine {
public:
    explicit ModeMachine(SafetyConfig cfg = {}) noexcept : cfg_(cfg) {}

    Mode step(const Inputs& in) noexcept {
        if (in.heartbeat_ns) {
            last_heartbeat_ns_ = *in.heartbeat_ns;
            have_heartbeat_ = true;
        }
        if (!started_) {
            started_ = true;
            boot_ns_ = latest_now_ns_ = in.now_ns;  // a required heartbeat is first due then
        }
        // Every timeout below is "now minus a stamp": a clock that went back would hide them,
        // for as long as it reads earlier than it once did (stamps of then lie in its future).
        const bool clock_back = in.now_ns < latest_now_ns_;
        if (!clock_back) latest_now_ns_ = in.now_ns;
        cause_ = clock_back ? FailsafeCause::kClockJump : failsafe_cause(in);
        if (cause_ != FailsafeCause::kNone) {
            if (mode_ != Mode::kDisarmed) mode_ = Mode::kFailsafe;
            permit_ = false;  // re-arming needs a deliberate move through "disarmed"
            can_armed_ = false;
            return mode_;
        }
        if (in.command) choose_flavour(*in.command, in.mode_switch);
        if (in.mode_switch == SwitchPosition::kLow) {
            mode_ = Mode::kDisarmed;
            permit_ = true;
            hold_ = false;
            can_armed_ = false;
            return mode_;
        }
        if (mode_ == Mode::kFailsafe) return mode_;  // causes cleared: neutral until switch low
        if (disarm_requested(in)) {
            mode_ = Mode::kDisarmed;
            hold_ = true;
            can_armed_ = false;
            return mode_;
        }
        if (in.command && in.command->arm == can::ArmRequest::kArm) apply_arm(in.now_ns);
        if (!permit_ || hold_) {
            mode_ = Mode::kDisarmed;
            return mode_;
        }
        if (in.mode_switch == SwitchPosition::kMiddle) {
            mode_ = Mode::kTeach;
        } else if (mode_ != Mode::kOverride) {
            mode_ = auto_mode_;
        }
        apply_override(in);
        return mode_;
    }

    [[nodiscard]] Mode mode() const noexcept { return mode_; }
    [[nodiscard]] FailsafeCause cause() const noexcept { return cause_; }
    [[nodiscard]] bool armed() const noexcept {
        return mode_ != Mode::kDisarmed && mode_ != Mode::kFailsafe;
    }
    [[nodiscard]] std::uint32_t refused_arms() const noexcept { return refused_arms_; }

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
    [[nodiscard]] bool host_alive(hal::StampNs now_ns) const noexcept {
        return have_heartbeat_ && now_ns - last_heartbeat_ns_ <= cfg_.heartbeat_timeout_ns;
    }
    [[nodiscard]] FailsafeCause failsafe_cause(const Inputs& in) const noexcept {
        if (in.camera_gone || in.now_ns - in.frame_stamp_ns > cfg_.camera_timeout_ns)
            return FailsafeCause::kStaleCamera;
        if (!in.rc_valid || in.now_ns - in.rc_stamp_ns > cfg_.rc_timeout_ns)
            return FailsafeCause::kRcLost;
        if (cfg_.heartbeat_required) {
            const hal::StampNs since = have_heartbeat_ ? last_heartbeat_ns_ : boot_ns_;
            if (in.now_ns - since > cfg_.heartbeat_timeout_ns) return FailsafeCause::kHeartbeatLost;
        } else if (can_armed_ && !host_alive(in.now_ns)) {
            return FailsafeCause::kHeartbeatLost;
        }
        if (in.last_step_ns > cfg_.loop_budget_ns) return FailsafeCause::kLoopOverrun;
        if (in.servo_fault) return FailsafeCause::kServoFault;
        const bool learner_steers = mode_ == Mode::kAutoSteer || mode_ == Mode::kAutoFull;
        if (learner_steers && in.lost_for_ns >= cfg_.lost_timeout_ns)
            return FailsafeCause::kLowConfidence;
        return FailsafeCause::kNone;
    }
    [[nodiscard]] static bool disarm_requested(const Inputs& in) noexcept {
        return in.can_disarm || (in.command && (in.command->arm == can::ArmRequest::kDisarm ||
                                                in.command->mode == can::ModeRequest::kDisarmed));
    }
    // The host chooses the auto flavour (teach or auto is the switch's to say) while the switch
    // is not at auto: there it would hand the learner the person's throttle (mid-drive, or by
    // a CAN disarm and arm).
    void choose_flavour(const can::Command& c, SwitchPosition sw) noexcept {
        if (sw == SwitchPosition::kHigh) return;
        if (c.mode == can::ModeRequest::kAutoSteer) auto_mode_ = Mode::kAutoSteer;
        if (c.mode == can::ModeRequest::kAutoFull) auto_mode_ = Mode::kAutoFull;
    }
    // ... and may release its own hold, inside what the switch allows, while it is alive.
    void apply_arm(hal::StampNs now_ns) noexcept {
        if (!hold_) return;
        if (!permit_ || !host_alive(now_ns)) {
            ++refused_arms_;
            return;
        }
        hold_ = false;
        can_armed_ = true;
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
    bool permit_ = false;     // the switch was seen low since boot or the last failsafe
    bool hold_ = false;       // disarmed by the host, until the switch goes low or it arms
    bool can_armed_ = false;  // armed by the host: its heartbeats are required
    bool started_ = false;
    bool have_heartbeat_ = false;
    hal::StampNs boot_ns_ = 0, last_heartbeat_ns_ = 0, latest_now_ns_ = 0;
    hal::StampNs centred_since_ns_ = -1;
    std::uint32_t refused_arms_ = 0;
};

}  // namespace solar::drive
