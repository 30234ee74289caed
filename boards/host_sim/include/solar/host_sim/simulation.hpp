// The whole simulated world in lockstep: vehicle physics, camera frames, teacher, metrics.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "solar/hal/types.hpp"
#include "solar/host_sim/render.hpp"
#include "solar/host_sim/scenario.hpp"
#include "solar/host_sim/teacher.hpp"
#include "solar/host_sim/vehicle.hpp"

namespace solar::host_sim {

struct ForkPassage {
    std::string taken;    // branch the car took
    std::string planned;  // branch the route plan named (empty if none)
};

struct Metrics {
    double elapsed_s = 0;
    double distance_m = 0;
    double mean_abs_offset_m = 0;
    double max_abs_offset_m = 0;
    double mean_abs_heading_err_rad = 0;
    double offroad_s = 0;
    int collisions = 0;
    int laps = 0;
    int interventions = 0;
    double autonomy_pct = 100;  // PilotNet: (1 - interventions * 6 s / elapsed) * 100
    std::vector<ForkPassage> forks;
    double follow_in_band_share = 0;  // person scenarios: share of time at the set distance
    double mean_follow_distance_m = 0;
};

class Simulation {
public:
    static constexpr hal::StampNs kPhysicsStepNs = 1'000'000'000 / 240;

    // render_frames = false skips the camera (teacher-only runs go much faster).
    explicit Simulation(Scenario sc, bool render_frames = true);
    // Parts of the world refer to each other: a simulation stays where it was built.
    Simulation(const Simulation&) = delete;
    Simulation& operator=(const Simulation&) = delete;

    [[nodiscard]] hal::StampNs now_ns() const { return now_ns_; }
    [[nodiscard]] double now_s() const { return static_cast<double>(now_ns_) * 1e-9; }
    [[nodiscard]] hal::StampNs frame_period_ns() const { return frame_period_ns_; }
    [[nodiscard]] hal::StampNs next_frame_ns() const { return next_frame_ns_; }

    // Runs physics up to t (frames, teacher and metrics at each frame time on the way).
    void advance_to(hal::StampNs t_ns);

    // The servo outputs as the car's ESC and steering servo receive them.
    void set_servo(hal::Channel c, hal::PulseUs p);
    [[nodiscard]] const hal::PulseCalibration& servo_calibration(hal::Channel c) const {
        return servo_cal_[hal::index(c)];
    }
    [[nodiscard]] hal::RcSample rc() const { return rc_; }
    // The last pulse each servo channel received (what the car's servo and ESC act on).
    [[nodiscard]] hal::PulseUs servo_pulse(hal::Channel c) const {
        return servo_pulse_[hal::index(c)];
    }

    // Latest rendered frame (luma or RGB per the scenario's camera).
    [[nodiscard]] const std::vector<std::uint8_t>& frame() const { return frame_; }
    [[nodiscard]] std::uint64_t frame_sequence() const { return frame_seq_; }
    [[nodiscard]] hal::StampNs frame_stamp_ns() const { return frame_stamp_ns_; }
    // Stops delivering frames (a dead camera), for failsafe tests.
    void set_camera_stalled(bool stalled) { camera_stalled_ = stalled; }
    // The transmitter out of range: RC samples are marked invalid (failsafe tests).
    void set_rc_lost(bool lost) { rc_lost_ = lost; }
    // A frozen receiver: its last sample stays, still marked valid, but no new one arrives.
    void set_rc_frozen(bool frozen) { rc_frozen_ = frozen; }
    // Simulated computing time of one loop step: the first servo write after each frame
    // comes this late (0 = instant). For loop-overrun tests.
    void set_step_cost_ns(hal::StampNs cost_ns) { step_cost_ns_ = cost_ns; }
    // Called by the servo: spends the step cost once per frame.
    void charge_step_cost();
    // Forks the car has passed so far (cheap; metrics() has the details).
    [[nodiscard]] std::size_t forks_passed() const { return tracker_.branches().size(); }
    [[nodiscard]] int laps() const { return tracker_.laps(); }
    // True from `within_m` before the next fork until it is clear which branch the car is on
    // (what a navigator that knows where the car is would use to time a route prior); a fork
    // just after a merge counts from the merge on, not while the car is still merging.
    [[nodiscard]] bool near_fork(double within_m) const;
    // Within `within_m` before the car's road joins one that another road joins too (a merge):
    // the side the car's way on lies to, against the other road taken backwards ("left" or
    // "right", seen from the car's road `within_m` before the joint); empty elsewhere.
    [[nodiscard]] std::string merge_side(double within_m) const;
    [[nodiscard]] Teacher& teacher() { return teacher_; }

    [[nodiscard]] Metrics metrics() const;
    [[nodiscard]] const Scenario& scenario() const { return sc_; }
    [[nodiscard]] const Ground& ground() const { return *ground_; }
    [[nodiscard]] const Renderer& renderer() const { return renderer_; }
    [[nodiscard]] const Vehicle& vehicle() const { return car_; }
    [[nodiscard]] Vehicle& vehicle() { return car_; }
    [[nodiscard]] const Teacher& teacher() const { return teacher_; }
    // The right ways to steer at the last frame (its view, the teacher's state then): a fork's
    // branches within kForkAheadM, an obstacle's sides within kObstacleAheadM.
    [[nodiscard]] const Alternatives& alternatives() const { return alternatives_; }
    [[nodiscard]] std::optional<std::array<double, 2>> person() const;
    // Car poses, one per frame (capacity reserved for the scenario's duration).
    [[nodiscard]] const std::vector<Pose2>& path() const { return path_; }
    [[nodiscard]] const std::vector<Upright>& uprights() const { return uprights_; }
    [[nodiscard]] LightState light() const;

    // Renders the current view into `out` (for tests and tools; does not touch the frame).
    void render_view(std::uint8_t* out, bool rgb) const;

private:
    void on_frame();

    Scenario sc_;
    std::unique_ptr<Ground> ground_;
    Renderer renderer_;
    Vehicle car_;
    Teacher teacher_;
    Alternatives alternatives_;
    RoadTracker tracker_;
    RoadPoint on_road_;  // where the tracker last put the car
    bool render_;
    hal::StampNs now_ns_ = 0;
    hal::StampNs frame_period_ns_;
    hal::StampNs next_frame_ns_ = 0;
    std::array<hal::PulseCalibration, hal::kServoChannels> servo_cal_{};
    hal::RcSample rc_{};
    std::vector<std::uint8_t> frame_;
    std::uint64_t frame_seq_ = 0;
    hal::StampNs frame_stamp_ns_ = 0;
    bool camera_stalled_ = false;
    bool rc_lost_ = false;
    bool rc_frozen_ = false;
    std::array<hal::PulseUs, hal::kServoChannels> servo_pulse_{};
    hal::StampNs step_cost_ns_ = 0;
    std::uint64_t charged_seq_ = 0;
    std::vector<Upright> uprights_;
    std::vector<Pose2> path_;
    double lighting_gain_ = 1.0;
    double person_loop_m_ = 0;  // length of the person's walk, closing leg included
    double pending_steer_ = 0, pending_speed_ = 0;

    // Metrics accumulators.
    double sum_abs_offset_ = 0, sum_abs_herr_ = 0, max_abs_offset_ = 0, samples_ = 0;
    double offroad_s_ = 0, distance_m_ = 0;
    int collisions_ = 0;
    std::vector<bool> touching_;
    double follow_in_band_ = 0, follow_sum_ = 0;
};

}  // namespace solar::host_sim
