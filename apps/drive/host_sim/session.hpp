// One drive session on host_sim: the firmware's loop on the simulated car, a person who
// teaches and then watches as safety driver, a navigator sending route priors over CAN, and
// the measures the report and the closed-loop tests read.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "drive/drive_loop.hpp"
#include "solar/host_sim/board.hpp"

namespace solar::drive::host_sim {

using Board = solar::host_sim::HostSimBoard;
using Devices = Board::Devices;
using Loop = DriveLoop<Board>;

// The drive settings for a car in this simulation (frame period, road region, limits, sticks).
Settings settings_for(const solar::host_sim::Simulation& sim);

struct SessionOptions {
    std::string scenario = "loop";  // name of a bundled scenario or a path to a JSON file
    double teach_s = 60;            // the person drives (and the car learns) this long
    int laps = 10;                  // then autonomous for this many laps ...
    double auto_s = 0;              // ... or this long (> 0; scenarios without laps need it)
    double auto_limit_s = 900;      // give up on laps after this long
    std::string storage_dir;        // where the car keeps its model files
    bool fresh_model = true;        // remove model files first (a car that knows nothing)
    bool route_priors = true;       // the navigator sends the route plan as priors
    // The navigator's plan: branch labels for successive forks, cycled. Empty: the same plan the
    // person drove by while teaching (the scenario's teacher route). Passages are judged by it.
    std::vector<std::string> route;
    std::optional<unsigned long long> seed;  // of the world (default: the scenario's)
    bool trace = true;                       // keep a per-step trace for the report
    std::string record;  // drive log stem (writes record.slog and record.sidx); empty: none
    double self_reinforce_rate = 0;  // Settings::self_reinforce_rate (0: off)
    // Person following by a tracked box (Settings::follow): the tracker starts on the box where
    // the person stands in the first frame, as a car builder would configure it.
    bool follow_tracker = false;
};

struct TracePoint {
    double t_s = 0;
    solar::host_sim::Pose2 pose;
    Mode mode = Mode::kDisarmed;
    float out_steer = 0, stick_steer = 0;
    int n_modes = 0, chosen = -1;
    std::array<float, config::kModes> mode_steer{}, mode_evidence{};
    bool needs_supervision = false;
    float match = 0, coherence = 0, evidence = 0;
    float match_flag = 0, match_lost = 0, coherence_flag = 0;  // the thresholds on this step
};

struct SessionResult {
    std::string scenario;
    std::string error;  // set if the session could not run
    BootReport boot;
    double teach_s = 0, auto_s = 0;
    // Measured over the autonomous part only.
    double autonomy_pct = 0;
    int interventions = 0;
    double mean_abs_offset_m = 0;
    double road_width_m = 0;
    double offroad_s = 0;
    int collisions = 0;
    int laps = 0;
    int fork_passages = 0, fork_correct = 0;  // correct: as the navigator's plan says
    bool follows = false;                     // a person-following scenario
    // Share of the steps the car itself drove (auto, not the safety driver's override) at the
    // set distance from the person, within the band.
    double follow_in_band_pct = 0;
    // With follow_tracker: the steps the car drove itself steering by the tracked box (share of
    // them), and the box's overlap with the person's true box (mean over the session's frames).
    double follow_box_steered_pct = 0;
    double follow_box_iou_mean = 0;
    track::Box follow_start_box;
    double follow_lost_s = -1;      // when the tracker lost the person (-1: it did not)
    int obstacle_passages = 0;      // obstacles the car came within 1 m of and left behind
    int obstacle_own_passages = 0;  // ... with nobody but the car driving while it was near
    // Share of the steps the car drove itself (auto modes, not the person's take-overs) with the
    // needs-supervision flag up.
    double supervision_flag_pct = 0;
    // Take-overs by the person from the car (each an intervention) and the share of them the
    // needs-supervision flag preceded within the second before (100 without any).
    int takeovers = 0;
    double flag_recall_pct = 100;
    // Percentiles (10, 50, 90) of the self-assessment match and of the chosen mode's coherence
    // over the autonomous steps with a prediction.
    std::array<double, 3> match_pct{}, coherence_pct{};
    std::uint64_t lessons = 0, saves = 0;
    std::uint64_t failsafe_steps = 0;  // steps in failsafe (a healthy car on its road has none)
    LoopCounters counters;
    std::vector<TracePoint> trace;
    cv::Mat map;      // top-down, path coloured by mode
    cv::Mat linkage;  // steering linkage, CV_64F kSteerChannels x kInputs
    std::uint64_t log_bytes = 0;
};

// Called after every loop step (tests use it to disturb the world or count allocations).
using StepHook = std::function<void(Devices&, Loop&, const StepRecord&)>;

// Runs the session with `brain` (statically allocated by the caller; reset if fresh_model).
SessionResult run_session(const SessionOptions& o, Brain& brain, const StepHook& hook = {});

// The settings the firmware uses on this simulated car (board description of host_sim).
Settings settings_for(const Devices& d);

// Where the person's legs and body (up to 0.9 m) appear in the camera's image now, or nothing
// (no person, behind the camera).
std::optional<track::Box> person_box(const solar::host_sim::Simulation& sim);

// BGR colour of each mode on the map (teach blue, auto green, override red, ...).
cv::Scalar mode_colour(Mode m);

}  // namespace solar::drive::host_sim
