// The simulated person with the RC transmitter: drives the lane centre (pure pursuit), takes
// branches by plan, passes obstacles, follows a walking person, or acts as safety driver.
#pragma once

#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "solar/hal/types.hpp"
#include "solar/host_sim/scenario.hpp"
#include "solar/host_sim/vehicle.hpp"

namespace solar::host_sim {

// Follows the car along the road graph: which road it is on, where, and (at forks) which
// branch it took, judged by which branch it stays closest to once they have separated.
class RoadTracker {
public:
    RoadTracker(const RoadNetwork& net, double x_m, double y_m);
    // Updates with the car's position; returns the road point on the current road. At the
    // end of a fork, `forced_next` (if >= 0) is the branch taken; otherwise it is judged.
    RoadPoint update(double x_m, double y_m, int forced_next = -1);
    [[nodiscard]] int road() const { return road_; }
    [[nodiscard]] int laps() const { return laps_; }
    // Branch labels in the order the car took them at forks.
    [[nodiscard]] const std::vector<std::string>& branches() const { return branches_; }
    // True while past a fork and not yet clear which branch the car is on.
    [[nodiscard]] bool undecided() const { return pending_fork_ >= 0; }

private:
    void enter(int road);
    const RoadNetwork& net_;
    int road_ = 0;
    long hint_ = 0;
    int pending_fork_ = -1;  // fork road whose branch is not decided yet
    int laps_ = 0;
    std::vector<std::string> branches_;
};

// Ideal command of a driver, before reaction delay and noise.
struct DriveCommand {
    double steer_rad = 0;
    double speed_mps = 0;
};

// Where the road offers more than one right way to steer: the ideal steering (before reaction
// delay and noise) towards each branch of a fork ahead, or round each passable side of an
// obstacle ahead. The dataset of `solar bench peers` marks these frames multimodal.
struct Alternatives {
    enum class Kind : std::uint8_t { kNone = 0, kFork = 1, kObstacle = 2 };
    Kind kind = Kind::kNone;
    int count = 0;  // valid steering angles (an obstacle with room on one side only: 1)
    std::array<double, 3> steer_rad{};
    double distance_m = 0;  // along the path, to the fork's end or to the obstacle
};

// The steering dataset's multimodal segments (`solar bench peers`): a fork's end within this far
// ahead, an obstacle within this far.
inline constexpr double kForkAheadM = 6, kObstacleAheadM = 3;

class Teacher {
public:
    Teacher(const Scenario& sc, const Vehicle& car, std::uint64_t seed);

    // Called once per camera frame with the true world state; `person` is where the walking
    // person is (if any). Produces the RC sticks for this frame.
    void update(double t_s, const Vehicle& car, const std::array<double, 2>* person);

    [[nodiscard]] hal::RcSample rc(hal::StampNs stamp_ns) const;
    // Labels the teacher decided at successive forks (its plan, as executed).
    [[nodiscard]] const std::vector<std::string>& decided() const { return decided_; }
    [[nodiscard]] bool intervening() const { return intervening_; }
    // True once the teacher watches instead of driving (safety mode, or after hand-over).
    [[nodiscard]] bool watching() const { return safety_; }
    [[nodiscard]] int interventions() const { return interventions_; }
    [[nodiscard]] DriveCommand last_command() const { return out_; }
    // The same before the reaction delay and the steering noise: what the teacher decided.
    [[nodiscard]] DriveCommand last_ideal() const { return ideal_; }
    // Alternatives from where the car is now: a fork whose end is within fork_within_m ahead,
    // else the nearest obstacle from half a metre behind the car to obstacle_within_m ahead.
    [[nodiscard]] Alternatives alternatives(const Vehicle& car, double fork_within_m,
                                            double obstacle_within_m) const;
    // The calibrations the sticks are expressed in (also the sim servo's).
    [[nodiscard]] static hal::PulseCalibration stick_calibration() { return {}; }

private:
    DriveCommand lane_command(const Vehicle& car);
    DriveCommand follow_command(const Vehicle& car, const std::array<double, 2>& person) const;
    std::string choose_branch(const Road& fork);
    // Whether the car needs the safety driver now (and, when intervening, whether it is calm).
    [[nodiscard]] bool in_danger(const Vehicle& car, const std::array<double, 2>* person) const;
    [[nodiscard]] bool calm(const Vehicle& car, const std::array<double, 2>* person) const;
    [[nodiscard]] bool obstacle_ahead(const Vehicle& car) const;
    double obstacle_offset(double path_s_m, double car_path_s_m);
    // How much of an obstacle's clearance the pursuit point takes, dt_m ahead of it.
    [[nodiscard]] static double pass_weight(double dt_m);
    void keep_to_the_cars_side(const Vehicle& car);

    const Scenario& sc_;
    TeacherSpec spec_;
    RoadTracker tracker_;
    std::mt19937_64 rng_;
    std::vector<std::string> decided_;
    int next_road_ = -1;  // decided successor of the current road
    int next_of_ = -1;    // ... decided for this road

    struct ObstacleOnRoad {
        int road;
        double s_m, offset_m, radius_m, appear_s;
        int side;  // +1 left, -1 right, 0 not chosen yet
    };
    std::vector<ObstacleOnRoad> obstacles_;
    double t_s_ = 0;

    std::vector<DriveCommand> delay_;  // reaction delay line (fixed size)
    std::size_t delay_head_ = 0;
    double noise_ = 0;  // Ornstein-Uhlenbeck steering noise
    DriveCommand out_, ideal_;
    bool active_ = true;   // sticks drive the car (false: safety driver watching)
    bool safety_ = false;  // the teacher is the safety driver
    bool intervening_ = false;
    bool evading_ = false;  // intervening for an obstacle: steering round it, looking closer
    int interventions_ = 0;
    double calm_s_ = 0;
    std::array<double, 2> last_person_{};
    bool have_person_ = false;
    double person_speed_mps_ = 0;  // the teacher's estimate of the walking pace
};

}  // namespace solar::host_sim
