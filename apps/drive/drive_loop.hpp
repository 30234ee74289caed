// The road follower's control loop, written once for any board: camera frame -> features ->
// qHebb prediction (route prior, local regression, self-assessment) -> mode and safety rules
// -> clamped, rate-limited servo outputs; lessons from the person's sticks; CAN commands in,
// telemetry out; the model saved periodically and on disarm without waiting for the medium.
// No heap, no exceptions. The safety model is tabled in apps/drive/README.md.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <optional>
#include <span>

#include "drive/brain.hpp"
#include "drive/can_protocol.hpp"
#include "drive/config.hpp"
#include "drive/follow.hpp"
#include "drive/modes.hpp"
#include "solar/hal/interfaces.hpp"

namespace solar::drive {

// What differs per car and per run (the board description plus overrides), with defaults.
struct Settings {
    SafetyConfig safety;
    int roi_top_row = 0;             // first image row of the road region (below the horizon)
    double steer_limit_rad = 0.4;    // what a full steering command means
    double max_speed_mps = 3.0;      // what full throttle means
    hal::PulseCalibration rc_steer;  // the transmitter's sticks as the RC input reports them
    hal::PulseCalibration rc_throttle;
    double steer_rate_per_s = 6.0;     // normalised steering change per second (lock to lock 1/3 s)
    double throttle_rise_per_s = 2.0;  // throttle may rise this fast; it falls at once
    double cautious_throttle = 0.6;    // throttle factor while supervision is needed
    int low_confidence_frames = 3;     // consecutive unsure frames that raise the flag
    int confident_frames = 10;         // consecutive sure frames that clear it
    // Two ways at once: a second mode with at least ambiguity_ratio of the strongest one's
    // evidence and at least ambiguity_spread from it (stick units), without a route prior to
    // pick one, in ambiguity_frames of the last ambiguity_window frames, is unsure as well
    // (the car between passing an obstacle on the left and going straight on; README).
    // ambiguity_frames 0: off.
    double ambiguity_ratio = 0.4;
    double ambiguity_spread = 0.5;
    int ambiguity_frames = 8;
    int ambiguity_window = 10;                        // at most 32
    hal::StampNs save_period_ns = 30 * hal::kNsPerS;  // while armed and learning
    double prior_softness = 0.15;  // of the route prior's side preference (stick units)
    // Self-reinforcement (ALGORITHMS.md 4): while the car drives itself and the self-assessment
    // says it may (match >= match_high and coherence >= coherence_high of the learner's params),
    // its own steering is a lesson at this rate. 0: off (the default; see the README's figures).
    double self_reinforce_rate = 0;
    // Person following by a tracked box (follow.hpp; the loop needs a Follower: use_follower).
    FollowSettings follow;

    // Why the car cannot be driven with these settings (empty: it can).
    [[nodiscard]] constexpr std::string_view error() const noexcept {
        if (const std::string_view e = safety.error(); !e.empty()) return e;
        if (const std::string_view e = follow.error(); !e.empty()) return e;
        if (!(steer_limit_rad > 0) || !(max_speed_mps > 0))
            return "the steering limit and the full-throttle speed must be positive";
        if (!(steer_rate_per_s > 0) || !(throttle_rise_per_s > 0))
            return "the output rate limits must be positive";
        if (!rc_steer.valid() || !rc_throttle.valid())
            return "the RC stick calibrations need min < centre < max";
        if (!(cautious_throttle >= 0 && cautious_throttle <= 1))
            return "the cautious throttle factor must be in [0, 1]";
        if (low_confidence_frames < 1 || confident_frames < 1 || save_period_ns <= 0 ||
            roi_top_row < 0)
            return "frame counts, the save period and the road region's row must be positive";
        if (!(ambiguity_ratio > 0 && ambiguity_ratio <= 1) || !(ambiguity_spread >= 0) ||
            ambiguity_window < 1 || ambiguity_window > 32 || ambiguity_frames < 0 ||
            ambiguity_frames > ambiguity_window)
            return "ambiguity: ratio in (0, 1], spread >= 0, 0 <= frames <= window, 1 <= window <= "
                   "32";
        if (!(prior_softness > 0) || !(self_reinforce_rate >= 0 && self_reinforce_rate < 1))
            return "the prior softness must be positive, self-reinforcement in [0, 1)";
        return {};
    }
};

// Everything one loop step decided, for telemetry, logs and reports.
struct StepRecord {
    hal::StampNs stamp_ns = 0;
    hal::StampNs step_ns = 0;  // computing time of this step
    bool have_frame = false;
    std::uint64_t frame_sequence = 0;
    Mode mode = Mode::kDisarmed;
    FailsafeCause cause = FailsafeCause::kNone;
    bool lesson = false;
    float stick_steer = 0, stick_throttle = 0;  // the person's sticks, -1..1
    float out_steer = 0, out_throttle = 0;      // what went to the servos, normalised
    bool predicted = false;                     // the learner had a mode to offer
    bool follow_trusted = false;  // person following: the tracked box is where the person is
    bool follow_lost = false;     // ... the tracker has lost the person since it started
    bool followed = false;        // ... and the box's learner had a steering to offer
    float follow_steer = 0, follow_throttle = 0;
    float pred_steer = 0;        // the learner's steering (chosen mode, refined)
    float pred_steer_assoc = 0;  // ... the chosen mode's own value before the regression
    float pred_throttle = 0;
    float evidence = 0, coherence = 0, match = 0;
    int n_modes = 0;
    std::array<float, config::kModes> mode_steer{};
    std::array<float, config::kModes> mode_evidence{};
    int chosen_mode = -1;
    can::RoutePrior route = can::RoutePrior::kNone;
    bool needs_supervision = false;
    bool self_reinforced = false;  // the car's own steering was learned from (Settings)
    bool lost = false;             // in a run of frames with match < match_lost or no prediction
    // The self-assessment's thresholds on this step (learn::Familiarity): relative to the
    // taught views once there were enough of them, otherwise the learner's absolute ones.
    float match_flag = 0, match_lost = 0, coherence_flag = 0;
    bool familiarity_relative = false;
    bool saved = false;  // a save of the models completed in this step
};

struct LoopCounters {
    std::uint64_t steps = 0, frames = 0, lessons = 0, rejected_lessons = 0, reinforcements = 0;
    std::uint64_t self_reinforcements = 0;
    std::uint64_t saves = 0, save_failures = 0, saves_blocked = 0;
    std::uint64_t can_tx_failures = 0, can_rx_frames = 0;
    std::uint64_t rc_bridge_frames = 0, servo_write_failures = 0, late_camera_waits = 0;
    // Frames not used: one the camera had delivered already (its sequence not newer), or one of
    // another size or format than the first (the model's features are the first's).
    std::uint64_t repeated_frames = 0, resized_frames = 0;
    // RC samples not used: a receiver glitch (rc_glitch); the last good sample holds, its age
    // counting towards the RC timeout.
    std::uint64_t rc_glitches = 0;
};

// A pulse no stick or switch sends: a stick beyond its calibration by more than a quarter of
// its travel, or a mode switch outside 450..2550 µs (a transmitter at 150 % sends about
// 730..2270 µs; car.toml accepts stick calibrations within 500..2500).
[[nodiscard]] constexpr bool rc_glitch(hal::PulseUs p, const hal::PulseCalibration& c) noexcept {
    const std::int32_t margin = (c.max.us - c.min.us) / 4;
    return p.us < c.min.us - margin || p.us > c.max.us + margin;
}
inline constexpr hal::PulseCalibration kModeSwitchGlitchBounds{{800}, {1500}, {2200}};

struct BootReport {
    ModelReport steer, throttle;
    learn::LoadError regression_error = learn::LoadError::kOk;  // as PairReport
    bool regression_loaded = false;
    learn::LoadError familiarity_error = learn::LoadError::kOk;
    bool familiarity_loaded = false;
    bool power_adopted = false;  // as PairReport
    bool rates_adopted = false;  // as PairReport
    bool may_save = true;        // false: the model file could not be read or put aside
    std::string_view refused;    // why the car will not arm (a bad configuration); empty: it may
    [[nodiscard]] bool ok() const noexcept { return refused.empty(); }
};

// Luma, RGB and YUYV frames: the features' channel count is the format's bytes per pixel.
[[nodiscard]] inline features::ImageView frame_view(const hal::Frame& f) noexcept {
    return {f.data, f.width, f.height, f.stride_bytes, hal::bytes_per_pixel(f.format)};
}

// `Devices` is the board's bundle of device objects (camera, servo, rc, can, clock, storage,
// watchdog). The loop borrows them and the Brain; it owns only small state.
template <hal::Board B, class Devices = typename B::Devices>
class DriveLoop {
public:
    // A saturated 1 Mbit/s bus brings ~9,000 frames a second, 900 in a step at 10 fps: a step
    // reads up to 1,024, so a disarm behind a flood is not left for a later step (as long as the
    // board's receive queue held it). Logs keep the first 32 of a step.
    static constexpr std::size_t kMaxCanPerStep = 1024;
    static constexpr std::size_t kLoggedCan = 32;
    static constexpr std::array<std::uint32_t, 2> kTxIds{can::kIdTelemetry, can::kIdStatus};

    DriveLoop(Devices& d, Brain& brain, const Settings& s) noexcept
        : d_(d),
          b_(brain),
          s_(s),
          modes_(s.safety),
          steer_enc_(config::steer_layout()),
          throttle_enc_(config::throttle_layout()),
          regression_enc_(config::FloatSteerLayout{config::kSteerLo, config::kSteerHi}) {}

    // Start-up: neutral outputs first (a restarted program must not inherit a pulse), the
    // configuration checked (refused: the car never arms), the transmit whitelist, the models.
    // No receive filters: every frame reaches the checked receiver, so unknown ones are counted.
    BootReport boot() noexcept {
        out_steer_ = out_throttle_ = 0;
        write_outputs();
        BootReport r;
        const std::size_t mode_ch = d_.rc.mode_channel();
        if (const std::string_view e = s_.error(); !e.empty())
            r.refused = e;
        else if (mode_ch < 2 || mode_ch >= hal::kRcChannels)
            r.refused = "the RC mode switch must be on channel index 2-7 (0 and 1 are the sticks)";
        if (s_.follow.enabled && !follower_ && r.refused.empty())
            r.refused = "person following by a tracked box is enabled but no Follower is in use";
        if (d_.can.set_filters({}) != hal::Status::kOk && r.refused.empty())
            r.refused = "the CAN bus refused to pass every frame to the receiver";
        if (d_.can.set_tx_whitelist(kTxIds) != hal::Status::kOk && r.refused.empty())
            r.refused = "the CAN bus refused the transmit whitelist";
        if (refused_.empty()) refused_ = r.refused;  // a pre-arm refusal (refuse()) stands
        r.refused = refused_;
        const PairReport models = load_models(d_.storage, kModelName, b_);
        r.steer = models.steer;
        r.throttle = models.throttle;
        r.regression_error = models.regression_error;
        r.regression_loaded = models.regression_loaded;
        r.familiarity_error = models.familiarity_error;
        r.familiarity_loaded = models.familiarity_loaded;
        r.power_adopted = models.power_adopted;
        r.rates_adopted = models.rates_adopted;
        r.may_save = may_save_ = models.may_save;
        last_frame_ns_ = d_.clock.now_ns();  // the camera's silence is counted from boot
        last_save_ns_ = last_frame_ns_;
        return r;
    }

    // Person following by a tracked box: the Follower (1.2 MB, static storage) the loop tracks,
    // learns and steers with where Settings::follow is enabled. Call before the first step.
    void use_follower(Follower& f) noexcept {
        follower_ = &f;
        follower_->reset();
    }
    [[nodiscard]] const Follower* follower() const noexcept { return follower_; }

    // A pre-arm check failed (e.g. the board's self-test at start-up): the car never arms, and
    // boot() reports `why`. Call before boot(); `why` must outlive the loop.
    void refuse(std::string_view why) noexcept {
        if (refused_.empty()) refused_ = why;
    }

    // One step: waits for the next frame (at most one frame period), then decides.
    StepRecord step() noexcept {
        // Wait no longer than a frame period, nor past the moment the camera becomes stale.
        const hal::StampNs start_ns = d_.clock.now_ns();
        hal::StampNs deadline_ns = start_ns + s_.safety.frame_period_ns;
        const hal::StampNs stale_ns = last_frame_ns_ + s_.safety.camera_timeout_ns + 1;
        if (stale_ns > start_ns && stale_ns < deadline_ns) deadline_ns = stale_ns;
        frame_ = d_.camera.wait_latest(deadline_ns);
        const hal::StampNs t0 = d_.clock.now_ns();
        // A wait that returns late is computing time lost like any other (an overrun). Time
        // moves in steps on some boards: a few milliseconds late is not yet late.
        const hal::StampNs late_ns = t0 - deadline_ns > 0 ? t0 - deadline_ns : 0;
        if (late_ns > s_.safety.loop_budget_ns / 4) ++counters_.late_camera_waits;
        d_.watchdog.kick();
        StepRecord r;
        r.stamp_ns = t0;
        if (frame_ && have_frame_shape_ && frame_->sequence <= last_sequence_) {
            ++counters_.repeated_frames;  // a frame seen already is no news from the road
            frame_.reset();
        }
        if (frame_ && have_frame_shape_ &&
            (frame_->width != shape_.width || frame_->height != shape_.height ||
             frame_->format != shape_.format)) {
            ++counters_.resized_frames;  // the learner knows the first frames' size only
            frame_.reset();
        }
        if (frame_) {
            if (!have_frame_shape_) shape_ = *frame_;
            have_frame_shape_ = true;
            last_sequence_ = frame_->sequence;
            r.have_frame = true;
            r.frame_sequence = frame_->sequence;
            // A frame is never newer than now: a driver stamping ahead (vivid stamps about a
            // frame period ahead) must not postpone the stale-camera failsafe.
            last_frame_ns_ = std::min(frame_->stamp_ns, t0);
            ++counters_.frames;
        }

        Inputs in;
        in.now_ns = t0;
        receive_can(in, t0);  // first: an RC bridge's pulses arrive over the bus
        const std::size_t mode_ch = d_.rc.mode_channel();  // checked at boot
        hal::RcSample rc = d_.rc.latest();
        if (rc.valid &&
            (rc_glitch(rc.pulse[0], s_.rc_steer) || rc_glitch(rc.pulse[1], s_.rc_throttle) ||
             (mode_ch < rc.pulse.size() &&
              rc_glitch(rc.pulse[mode_ch], kModeSwitchGlitchBounds)))) {
            ++counters_.rc_glitches;
            rc = last_good_rc_;  // its stamp is the good one's: the RC timeout runs on
        } else if (rc.valid) {
            last_good_rc_ = rc;
        }
        in.stick_steer = s_.rc_steer.to_normalised(rc.pulse[0]);
        in.stick_throttle = s_.rc_throttle.to_normalised(rc.pulse[1]);
        in.mode_switch =
            mode_ch < rc.pulse.size() ? switch_position(rc.pulse[mode_ch]) : SwitchPosition::kLow;
        in.rc_valid = rc.valid;
        in.rc_stamp_ns = rc.stamp_ns;
        in.frame_stamp_ns = last_frame_ns_;
        // A camera that can tell it has failed (a V4L2 device error, an unplug) is stale at
        // once, not after the timeout.
        if constexpr (requires { d_.camera.streaming(); })
            in.camera_gone = !frame_ && !d_.camera.streaming();
        in.last_step_ns = last_step_ns_;
        // A loop that did not run for longer than a frame period and its budget (the process
        // stopped, the machine paused) held the last outputs all that while: an overrun too.
        if (last_t0_ns_ > 0 &&
            t0 - last_t0_ns_ > s_.safety.frame_period_ns + s_.safety.loop_budget_ns)
            in.last_step_ns =
                std::max(in.last_step_ns, t0 - last_t0_ns_ - s_.safety.frame_period_ns);
        last_t0_ns_ = t0;
        in.servo_fault = servo_fault_;
        // Lost for how long while the learner steered (as of the previous frame): counted from
        // the episode's start or from when the learner last took the steering, if later.
        const bool was_steering =
            modes_.mode() == Mode::kAutoSteer || modes_.mode() == Mode::kAutoFull;
        if (!was_steering) steering_since_ns_ = t0;
        in.lost_for_ns = lost_ ? t0 - std::max(lost_since_ns_, steering_since_ns_) : 0;
        if (in.command) {
            route_ = in.command->route;
            // Fail closed: every command carries the host's limit, 0 stands the car still.
            speed_limit_mps_ = in.command->speed_limit_mps;
        }
        r.route = route_;
        r.stick_steer = static_cast<float>(in.stick_steer);
        r.stick_throttle = static_cast<float>(in.stick_throttle);

        const bool was_armed = modes_.armed();
        if (refused_.empty()) r.mode = modes_.step(in);  // a refused car never arms
        r.cause = modes_.cause();
        const Authority a = refused_.empty() ? modes_.authority(in) : Authority{};

        const bool features_ok = frame_ && b_.features.compute(view(*frame_), s_.roi_top_row);
        if (features_ok) b_.thumb_to_float();
        if (features_ok) predict(r);
        update_confidence(r, features_ok, t0);
        follow(r);

        // Outputs.
        double steer = 0, throttle = 0;
        if (!a.neutral) {
            // Following a person, the box's learner steers while the box is trusted.
            if (a.person_steers)
                steer = in.stick_steer;
            else if (a.learner_steers && r.followed)
                steer = r.follow_steer;
            else if (a.learner_steers && r.predicted)
                steer = r.pred_steer;
            if (a.person_throttles)
                throttle = in.stick_throttle;
            else if (a.learner_throttles && (r.followed || r.predicted))
                throttle = static_cast<double>(r.followed ? r.follow_throttle : r.pred_throttle) *
                           (r.needs_supervision ? s_.cautious_throttle : 1.0);
            if (a.learner_throttles && speed_limit_mps_)
                throttle = std::min(throttle, *speed_limit_mps_ / s_.max_speed_mps);
            if (a.learner_steers && !r.predicted && !r.followed)
                throttle = 0;  // nothing to steer by: stop
        }
        apply_outputs(steer, throttle, a.neutral, t0, r);

        // Learning: the person's own commands are the lesson.
        if (a.lesson && features_ok) learn(in, r);
        if (a.lesson && r.follow_trusted) follower_->learn(in.stick_steer, in.stick_throttle);
        // Feedback judges what the car did: only while it drove itself.
        // (Not while the box steered: the road learner did not choose that action.)
        if (in.command && in.command->feedback != can::Feedback::kNone && a.learner_steers &&
            features_ok && r.predicted && !r.followed) {
            const auto act = steer_code(r.out_steer);
            if (b_.steer.reinforce(b_.features.input, act,
                                   in.command->feedback == can::Feedback::kGood) ==
                learn::Result::kOk)
                ++counters_.reinforcements;
            dirty_ = true;
        }
        if (s_.self_reinforce_rate > 0 && a.learner_steers && !a.lesson && features_ok &&
            r.predicted && !r.needs_supervision && !r.followed)
            self_reinforce(r);

        // Persistence: periodically while armed, and when the car is disarmed. The write is
        // started here and completes in the background (Storage::begin_write).
        if (was_armed && !modes_.armed()) save_wanted_ = true;
        if (modes_.armed() && t0 - last_save_ns_ >= s_.save_period_ns) save_wanted_ = true;
        if (saving_) r.saved = poll_save();
        if (save_wanted_ && dirty_ && !saving_) {
            save_wanted_ = false;
            if (begin_save(t0)) r.saved = poll_save();
        }

        send_telemetry(r);
        const hal::StampNs t1 = d_.clock.now_ns();
        last_step_ns_ = t1 - t0 + late_ns;
        r.step_ns = last_step_ns_;
        ++counters_.steps;
        return r;
    }

    // At shutdown: the outputs neutral first (the car stops before anything waits), then both
    // models saved, waiting for the medium while the watchdog is kept fed. True if written.
    bool shutdown(hal::StampNs now_ns) noexcept {
        out_steer_ = out_throttle_ = 0;
        write_outputs();
        return save(now_ns);
    }
    // Saves both models now and waits for the medium. True if written.
    bool save(hal::StampNs now_ns) noexcept {
        const auto wait = [&] {
            d_.watchdog.kick();
            d_.clock.sleep_until(d_.clock.now_ns() + hal::kNsPerMs);
        };
        while (saving_ && !poll_save()) wait();
        if (!begin_save(now_ns)) return false;
        while (saving_) {
            if (poll_save()) return true;
            if (saving_) wait();
        }
        return false;
    }

    [[nodiscard]] const std::optional<hal::Frame>& frame() const noexcept { return frame_; }
    [[nodiscard]] const Settings& settings() const noexcept { return s_; }
    [[nodiscard]] const LoopCounters& counters() const noexcept { return counters_; }
    [[nodiscard]] const can::RxCounters& can_counters() const noexcept {
        return receiver_.counters();
    }
    [[nodiscard]] const ModeMachine& modes() const noexcept { return modes_; }
    [[nodiscard]] const Brain& brain() const noexcept { return b_; }
    // CAN frames this step received (accepted or not) and sent, for candump logs.
    [[nodiscard]] std::span<const hal::CanFrame> can_received() const noexcept {
        return {rx_.data(), n_rx_ < kLoggedCan ? n_rx_ : kLoggedCan};
    }
    [[nodiscard]] std::span<const hal::CanFrame> can_sent() const noexcept {
        return {tx_.data(), n_tx_};
    }

    [[nodiscard]] static features::ImageView view(const hal::Frame& f) noexcept {
        return frame_view(f);
    }

private:
    // Every frame waiting (up to kMaxCanPerStep): a disarm from any of them stands, the last
    // trusted command sets the rest. The bus does not return our own frames (hal::CanBus), so
    // a frame with our ids is another node's and counted as a fault by the receiver.
    void receive_can(Inputs& in, hal::StampNs now_ns) noexcept {
        n_rx_ = 0;
        hal::CanFrame f;
        while (n_rx_ < kMaxCanPerStep && d_.can.receive(f, 0) == hal::Status::kOk) {
            if (n_rx_ < kLoggedCan) rx_[n_rx_] = f;
            ++n_rx_;
            ++counters_.can_rx_frames;
            can::Command c;
            switch (receiver_.accept(f, c)) {
                case can::Receiver::Kind::kCommand:
                    in.command = c;
                    if (c.arm == can::ArmRequest::kDisarm || c.mode == can::ModeRequest::kDisarmed)
                        in.can_disarm = true;
                    break;
                case can::Receiver::Kind::kDisarm:
                    in.can_disarm = true;
                    break;
                case can::Receiver::Kind::kHeartbeat:
                    in.heartbeat_ns = now_ns;
                    break;
                case can::Receiver::Kind::kRcBridgeA:
                    ++counters_.rc_bridge_frames;
                    for (std::size_t i = 0; i < 4; ++i)
                        bridge_.pulse[i].us =
                            static_cast<std::int32_t>(can::get(f, can::kRcBridgeASignals[i]));
                    bridge_a_ = true;
                    break;
                case can::Receiver::Kind::kRcBridgeB:
                    ++counters_.rc_bridge_frames;
                    // A sample is whole with both frames: B (in sequence) completes the A before.
                    if constexpr (hal::RcFedByCan<typename B::Rc>) {
                        if (!bridge_a_) break;
                        for (std::size_t i = 0; i < 3; ++i)
                            bridge_.pulse[4 + i].us =
                                static_cast<std::int32_t>(can::get(f, can::kRcBridgeBSignals[i]));
                        bridge_.valid = can::get(f, can::kRcBridgeBSignals[3]) != 0;
                        bridge_.stamp_ns = now_ns;
                        d_.rc.feed(bridge_);
                        bridge_a_ = false;
                    }
                    break;
                case can::Receiver::Kind::kDropped:
                    break;
            }
        }
    }

    void predict(StepRecord& r) noexcept {
        using L = config::LearnerScalar;
        channels::Dense<L, config::kSteerChannels> u;
        std::optional<channels::Dense<L, config::kSteerChannels>> prior;
        if (route_ == can::RoutePrior::kLeft)
            prior = learn::prior_side(steer_enc_.layout(), false, L(0.f),
                                      L(static_cast<float>(s_.prior_softness)));
        else if (route_ == can::RoutePrior::kRight)
            prior = learn::prior_side(steer_enc_.layout(), true, L(0.f),
                                      L(static_cast<float>(s_.prior_softness)));
        else if (route_ == can::RoutePrior::kStraight)
            prior = learn::prior_towards(steer_enc_.layout(), L(0.f), L(0.3f));
        // Where a route prior will pick among the modes, the vote keeps them all (the plain
        // divergence); elsewhere the learner's own power lets the most specific inputs decide
        // (config.hpp).
        // The same pass over the input's columns projects the input for the self-assessment.
        config::SteerLearner::Projection projection;
        if (!b_.steer.predict(
                b_.features.input, u,
                prior ? config::kPriorDivergencePower : b_.steer.params().divergence_power,
                &projection))
            return;
        const auto sel =
            learn::select_mode<config::kModes>(steer_enc_.layout(), u, prior ? &*prior : nullptr);
        if (!sel.ok()) return;
        r.n_modes = sel.modes.count;
        for (int i = 0; i < sel.modes.count; ++i) {
            r.mode_steer[static_cast<std::size_t>(i)] = static_cast<float>(sel.modes[i].value);
            r.mode_evidence[static_cast<std::size_t>(i)] =
                static_cast<float>(sel.modes[i].evidence);
        }
        r.chosen_mode = sel.chosen;
        // With a route prior the steering comes from û ⊙ prior: at a fork whose branches are
        // too close to decode apart, it leans to the commanded side of the merged mode.
        const channels::Mode<L>& ml = sel.weighted ? *sel.weighted : sel.mode();
        if (prior) u = u.cwiseProduct(*prior);
        // The regressions are float (for a fixed learner: its mode and vote converted; the
        // vote's block-floating-point scale cancels in the refinement's weighted mean).
        const channels::Mode<float> m{static_cast<float>(ml.value), static_cast<float>(ml.evidence),
                                      static_cast<float>(ml.coherence),
                                      static_cast<float>(ml.position)};
        const channels::Dense<float, config::kSteerChannels> uf = u.template cast<float>();
        r.pred_steer_assoc = m.value;
        const config::Scalar refined = b_.regression.refine(m, uf, b_.thumb(), m.value);
        if (!std::isfinite(refined)) return;  // a broken estimate is nothing to steer by: stop
        r.pred_steer = std::clamp(refined, config::kSteerLo, config::kSteerHi);
        r.evidence = m.evidence;
        r.coherence = m.coherence;
        r.match = static_cast<float>(b_.steer.match(projection, steer_code(r.pred_steer)));

        channels::Dense<L, config::kThrottleChannels> ut;
        if (b_.throttle.predict(b_.features.input, ut)) {
            const auto ts = learn::select_mode<1>(throttle_enc_.layout(), ut);
            if (ts.ok())
                r.pred_throttle = std::clamp(static_cast<float>(ts.mode().value), 0.f, 1.f);
        }
        r.predicted = true;
    }

    // Person following: the tracker starts on the first frame of teaching after the car is armed
    // (the person, with the sticks, stands in the start box; never straight into auto), then
    // follows the box in every frame until it loses the person; disarmed, it stops, and starts
    // again when the car is armed and taught anew. The box steers only once it has been taught
    // since that start (Follower::kLessonsBeforeSteering).
    void follow(StepRecord& r) noexcept {
        if (!follower_ || !s_.follow.enabled) return;
        if (!modes_.armed()) {
            follower_->stop();
            return;
        }
        if (!frame_) return;
        const features::ImageView v = view(*frame_);
        if (!follower_->started()) {
            if (r.mode != Mode::kTeach || !follower_->start(v, s_.follow)) return;
        } else {
            (void)follower_->observe(v, s_.follow);
        }
        r.follow_trusted = follower_->trusted();
        r.follow_lost = follower_->lost();
        r.followed = follower_->predict(r.follow_steer, r.follow_throttle);
    }

    void update_confidence(StepRecord& r, bool features_ok, hal::StampNs now_ns) noexcept {
        const learn::Params& p = b_.steer.params();
        const auto th = b_.familiarity.thresholds(static_cast<float>(p.match_low),
                                                  static_cast<float>(p.coherence_low));
        r.match_flag = th.match_flag, r.match_lost = th.match_lost;
        r.coherence_flag = th.coherence_flag, r.familiarity_relative = th.relative;
        const bool unrecognised = !r.predicted || r.match < th.match_lost;
        // Under a route prior the vote is the plain divergence, whose window coherence is an
        // order of magnitude below the cubed vote's on the same view (merge's loops: 0.002-0.006
        // against 0.05-0.16), and the prior itself settles which way: only the match is judged.
        const bool coherence_judged = r.route == can::RoutePrior::kNone;
        const bool two_ways = push_two_ways(r, features_ok);
        const bool unsure = unrecognised || r.match < th.match_flag ||
                            (coherence_judged && r.coherence < th.coherence_flag) || two_ways;
        if (unsure) {
            ++unsure_run_, sure_run_ = 0;
            if (unsure_run_ >= s_.low_confidence_frames) needs_supervision_ = true;
        } else {
            ++sure_run_, unsure_run_ = 0;
            if (sure_run_ >= s_.confident_frames) needs_supervision_ = false;
        }
        // A lost episode starts at its first unrecognised frame and ends after as many
        // recognised ones in a row as clear the flag. A step without a frame is neither (a
        // silent camera is the camera timeout's).
        if (!features_ok) {
            // neither
        } else if (unrecognised) {
            if (!lost_) lost_since_ns_ = now_ns;
            lost_ = true;
            recognised_run_ = 0;
        } else if (lost_ && ++recognised_run_ >= s_.confident_frames) {
            lost_ = false;
        }
        r.needs_supervision = needs_supervision_;
        r.lost = lost_;
    }

    // Enters this frame into the two-ways window (every frame, whatever else is unsure), then
    // says whether the last ambiguity_window frames held two ways ambiguity_frames times
    // (Settings). A step without a frame adds nothing; a route prior empties the window (it
    // picks the way).
    bool push_two_ways(const StepRecord& r, bool features_ok) noexcept {
        if (s_.ambiguity_frames == 0) return false;
        if (r.route != can::RoutePrior::kNone) {
            ambiguity_bits_ = 0;
            return false;
        }
        if (!features_ok) return std::popcount(ambiguity_bits_) >= s_.ambiguity_frames;
        // Modes come strongest first (channels::Modes).
        const double strongest = r.predicted ? static_cast<double>(r.mode_evidence[0]) : 0.0;
        bool two_ways = false;
        for (int i = 1; strongest > 0 && i < r.n_modes && !two_ways; ++i) {
            const auto u = static_cast<std::size_t>(i);
            two_ways = static_cast<double>(r.mode_evidence[u]) >= s_.ambiguity_ratio * strongest &&
                       std::abs(static_cast<double>(r.mode_steer[u] - r.mode_steer[0])) >=
                           s_.ambiguity_spread;
        }
        const std::uint32_t mask = s_.ambiguity_window >= 32
                                       ? ~std::uint32_t{0}
                                       : (std::uint32_t{1} << s_.ambiguity_window) - 1;
        ambiguity_bits_ = ((ambiguity_bits_ << 1) | (two_ways ? 1u : 0u)) & mask;
        return std::popcount(ambiguity_bits_) >= s_.ambiguity_frames;
    }

    void apply_outputs(double steer, double throttle, bool neutral, hal::StampNs now_ns,
                       StepRecord& r) noexcept {
        // A clock that went backwards gives no time to move in (and no negative interval).
        const double dt_s = last_out_ns_ > 0 && now_ns > last_out_ns_
                                ? static_cast<double>(now_ns - last_out_ns_) * 1e-9
                                : 0.0;
        last_out_ns_ = now_ns;
        if (!std::isfinite(steer) || !std::isfinite(throttle)) neutral = true;  // stop
        steer = std::clamp(steer, -1.0, 1.0);
        throttle = std::clamp(throttle, -1.0, 1.0);
        if (neutral) {
            out_steer_ = 0, out_throttle_ = 0;  // failsafe and disarm are never rate-limited
        } else {
            const double ds = s_.steer_rate_per_s * dt_s;
            out_steer_ = std::clamp(steer, out_steer_ - ds, out_steer_ + ds);
            // Towards zero at once (through zero when reversing); away from it, forward or
            // reverse, at most throttle_rise_per_s.
            if (throttle * out_throttle_ < 0) out_throttle_ = 0;
            const double rise = s_.throttle_rise_per_s * dt_s;
            if (std::abs(throttle) <= std::abs(out_throttle_))
                out_throttle_ = throttle;
            else
                out_throttle_ = throttle > 0 ? std::min(throttle, out_throttle_ + rise)
                                             : std::max(throttle, out_throttle_ - rise);
        }
        write_outputs();
        r.out_steer = static_cast<float>(out_steer_);
        r.out_throttle = static_cast<float>(out_throttle_);
    }

    // Both channels, every step; a failed write is a failsafe cause on the next step.
    void write_outputs() noexcept {
        const hal::Status st = d_.servo.write(
            hal::Channel::kSteering,
            d_.servo.calibration(hal::Channel::kSteering).from_normalised(out_steer_));
        const hal::Status tt = d_.servo.write(
            hal::Channel::kThrottle,
            d_.servo.calibration(hal::Channel::kThrottle).from_normalised(out_throttle_));
        servo_fault_ = st != hal::Status::kOk || tt != hal::Status::kOk;
        if (servo_fault_) ++counters_.servo_write_failures;
    }

    // Serialises both models (the snapshot the write carries) and starts writing them.
    bool begin_save(hal::StampNs now_ns) noexcept {
        last_save_ns_ = now_ns;
        if (!may_save_) {
            ++counters_.saves_blocked;  // the file there could not be read: never overwrite it
            return false;
        }
        const std::size_t n = serialise_models(b_);
        if (n == 0 ||
            d_.storage.begin_write(kModelName, std::span<const std::byte>(b_.buffer.data(), n)) !=
                hal::Status::kOk) {
            ++counters_.save_failures;
            return false;
        }
        saving_ = true;
        dirty_ = false;  // lessons from now on make it dirty again
        return true;
    }
    // True when the save in flight completed in good order now.
    bool poll_save() noexcept {
        const hal::Status st = d_.storage.poll_write();
        if (st == hal::Status::kNotReady) return false;
        saving_ = false;
        if (st == hal::Status::kOk) {
            ++counters_.saves;
            return true;
        }
        ++counters_.save_failures;
        dirty_ = true;
        return false;
    }

    void learn(const Inputs& in, StepRecord& r) noexcept {
        const auto target = static_cast<float>(std::clamp(in.stick_steer, -1.0, 1.0));
        const auto u = steer_code(target);
        const auto ut = learn::output_from<config::LearnerScalar, config::kThrottleChannels>(
            throttle_enc_.encode(config::LearnerScalar(
                static_cast<float>(std::clamp(in.stick_throttle, 0.0, 1.0)))));
        const bool ok = b_.steer.update(b_.features.input, u) == learn::Result::kOk &&
                        b_.throttle.update(b_.features.input, ut) == learn::Result::kOk;
        if (!ok) {
            ++counters_.rejected_lessons;
            return;
        }
        // The regressions are float: a fixed learner's code is made again for them.
        if constexpr (config::kFixedLearner)
            b_.regression.train(b_.thumb(), target,
                                learn::output_from<config::Scalar, config::kSteerChannels>(
                                    regression_enc_.encode(target)));
        else
            b_.regression.train(b_.thumb(), target, u);
        // Frames the person drives by choice (not the take-overs, which are the unfamiliar
        // ones) say how familiar a taught view looks, once the learner knows something.
        if (r.predicted && r.mode == Mode::kTeach &&
            b_.steer.samples() > b_.familiarity.params().min_lessons)
            b_.familiarity.add(r.match, r.coherence);
        ++counters_.lessons;
        r.lesson = true;
        dirty_ = true;
    }

    // The car's own steering as a lesson, where the self-assessment is sure of it: the action
    // just executed (what the servo got), as CAN feedback reinforces.
    void self_reinforce(StepRecord& r) noexcept {
        const auto act = steer_code(r.out_steer);
        const auto as = b_.steer.assess(b_.features.input, act, config::LearnerScalar(r.coherence));
        if (!as.may_self_reinforce) return;
        if (b_.steer.strengthen(b_.features.input, act, s_.self_reinforce_rate) !=
            learn::Result::kOk)
            return;
        ++counters_.self_reinforcements;
        r.self_reinforced = true;
        dirty_ = true;
    }

    void send_telemetry(const StepRecord& r) noexcept {
        n_tx_ = 0;
        can::Telemetry t;
        t.steer_rad = static_cast<double>(r.out_steer) * s_.steer_limit_rad;
        t.throttle = std::max(0.f, r.out_throttle);
        t.evidence = r.evidence;
        t.coherence = r.coherence;
        t.mode = static_cast<std::uint8_t>(r.mode);
        t.needs_supervision = r.needs_supervision;
        t.failsafe = r.mode == Mode::kFailsafe;
        t.armed = modes_.armed();
        t.override_active = r.mode == Mode::kOverride;
        t.counter = tlm_counter_++;
        can::Status st;
        st.loop_time_us = static_cast<double>(last_step_ns_) / 1000.0;
        st.failsafe_cause = static_cast<std::uint8_t>(r.cause);
        st.match = r.match;
        st.can_dropped = receiver_.counters().dropped();
        for (hal::CanFrame f : {can::pack(t), can::pack(st)}) {
            f.stamp_ns = r.stamp_ns;
            if (d_.can.send(f) != hal::Status::kOk) ++counters_.can_tx_failures;
            tx_[n_tx_++] = f;
        }
    }

    Devices& d_;
    Brain& b_;
    Follower* follower_ = nullptr;
    Settings s_;
    ModeMachine modes_;
    channels::Encoder<channels::Cos2Basis, config::SteerLayout> steer_enc_;
    channels::Encoder<channels::Cos2Basis, config::ThrottleLayout> throttle_enc_;
    channels::Encoder<channels::Cos2Basis, config::FloatSteerLayout> regression_enc_;

    // A steering value (stick units) as the learners' output code.
    [[nodiscard]] auto steer_code(float steer) const noexcept {
        return learn::output_from<config::LearnerScalar, config::kSteerChannels>(
            steer_enc_.encode(config::LearnerScalar(steer)));
    }
    can::Receiver receiver_;
    std::optional<hal::Frame> frame_;
    hal::Frame shape_{};  // the first frame's size and format (its pixels are not kept)
    bool have_frame_shape_ = false;
    std::uint64_t last_sequence_ = 0;
    hal::RcSample last_good_rc_{};  // invalid until a good sample came
    LoopCounters counters_;
    can::RoutePrior route_ = can::RoutePrior::kNone;
    std::optional<double> speed_limit_mps_;  // the host's last limit; none before any command
    hal::StampNs last_frame_ns_ = 0, last_step_ns_ = 0, last_save_ns_ = 0, last_t0_ns_ = 0;
    hal::StampNs last_out_ns_ = 0;
    double out_steer_ = 0, out_throttle_ = 0;
    int unsure_run_ = 0, sure_run_ = 0;
    std::uint32_t ambiguity_bits_ = 0;  // the last frames' two-ways bits, newest lowest
    bool needs_supervision_ = false;
    bool lost_ = false;
    int recognised_run_ = 0;
    hal::StampNs lost_since_ns_ = 0, steering_since_ns_ = 0;
    bool dirty_ = false;
    bool saving_ = false, save_wanted_ = false, may_save_ = true;
    bool servo_fault_ = false;
    std::string_view refused_;
    hal::RcSample bridge_{};  // the RC bridge's sample being assembled (RC_BRIDGE_A, then B)
    bool bridge_a_ = false;
    std::uint8_t tlm_counter_ = 0;
    std::array<hal::CanFrame, kLoggedCan> rx_{};
    std::array<hal::CanFrame, 2> tx_{};
    std::size_t n_rx_ = 0, n_tx_ = 0;
};

}  // namespace solar::drive
