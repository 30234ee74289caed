// One drive session on host_sim (see session.hpp): teach, hand over, drive, measure.
#include "session.hpp"

#include "drive/drive_log.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>

#include "solar/host_sim/map_view.hpp"
#include "solar/host_sim/scenario.hpp"

namespace solar::drive::host_sim {

namespace hs = solar::host_sim;

Settings settings_for(const Devices& d) {
    return settings_for(d.sim);
}

Settings settings_for(const hs::Simulation& sim) {
    Settings s;
    s.safety = SafetyConfig::for_frame_period(sim.frame_period_ns());
    s.roi_top_row =
        static_cast<int>(std::ceil(sim.renderer().horizon_row())) + config::kRowsBelowHorizon;
    s.steer_limit_rad = sim.scenario().car.steer_limit_rad;
    s.max_speed_mps = sim.scenario().car.max_speed_mps;
    s.rc_steer = hs::Teacher::stick_calibration();
    s.rc_throttle = hs::Teacher::stick_calibration();
    return s;
}

std::optional<track::Box> person_box(const hs::Simulation& sim) {
    const auto who = sim.person();
    if (!who || !sim.scenario().person) return std::nullopt;
    const hs::Pose2 cam = sim.vehicle().camera_pose();
    const double dx = (*who)[0] - cam.x_m, dy = (*who)[1] - cam.y_m;
    const double c = std::cos(cam.heading_rad), sn = std::sin(cam.heading_rad);
    const double fwd = c * dx + sn * dy, left = -sn * dx + c * dy;
    const double r = sim.scenario().person->radius_m;
    double ub = 0, vb = 0, ut = 0, vt = 0;
    const hs::Renderer& cam_r = sim.renderer();
    if (!cam_r.project(fwd, left, 0, ub, vb) || !cam_r.project(fwd, left, 0.9, ut, vt))
        return std::nullopt;
    const double half_w = cam_r.focal_px() * r / fwd;  // as the renderer draws an upright
    const double top = std::max(0.0, vt), bottom = std::min(double(cam_r.height()), vb);
    if (!(bottom - top >= 4) || !(half_w >= 2)) return std::nullopt;
    return track::Box{static_cast<float>(ub - half_w), static_cast<float>(top),
                      static_cast<float>(2 * half_w), static_cast<float>(bottom - top)};
}

cv::Scalar mode_colour(Mode m) {
    switch (m) {
        case Mode::kTeach:
            return {230, 120, 30};
        case Mode::kAutoSteer:
        case Mode::kAutoFull:
            return {40, 200, 40};
        case Mode::kOverride:
            return {40, 40, 230};
        case Mode::kFailsafe:
            return {0, 200, 255};
        case Mode::kDisarmed:
            break;
    }
    return {200, 200, 200};
}

namespace {

constexpr double kPriorLeadM = 6.0;  // the navigator names the branch this far before a fork
constexpr double kMergeLeadM = 3.0;  // ... and the side of the car's own road before a merge

can::RoutePrior prior_of(const std::string& label) {
    if (label == "left") return can::RoutePrior::kLeft;
    if (label == "right") return can::RoutePrior::kRight;
    if (label == "straight") return can::RoutePrior::kStraight;
    return can::RoutePrior::kNone;
}

}  // namespace

SessionResult run_session(const SessionOptions& o, Brain& brain, const StepHook& hook) {
    SessionResult res;
    std::string error;
    auto sc = hs::load_scenario(hs::resolve_scenario(o.scenario), error);
    if (!sc) {
        res.error = error;
        return res;
    }
    res.scenario = sc->name;
    if (o.seed) sc->seed = *o.seed;
    const bool by_laps = o.auto_s <= 0;
    const double auto_budget_s = by_laps ? o.auto_limit_s : o.auto_s;
    sc->teacher.hand_over_s = o.teach_s;
    sc->duration_s = o.teach_s + auto_budget_s + 2;
    res.follows = sc->teacher.mode == hs::TeacherSpec::Mode::kFollow;
    const std::vector<std::string> route = o.route.empty() ? sc->teacher.route : o.route;
    const double follow_m = sc->teacher.follow_m, band_m = sc->teacher.follow_band_m;

    std::error_code ec;
    std::filesystem::create_directories(o.storage_dir, ec);
    if (ec) {
        res.error = "cannot create " + o.storage_dir + ": " + ec.message();
        return res;
    }
    if (o.fresh_model) {
        std::filesystem::remove(std::filesystem::path(o.storage_dir) / std::string(kModelName), ec);
        brain.reset();
    }
    auto dev = std::make_unique<Devices>(std::move(*sc), o.storage_dir, true);
    hs::Simulation& sim = dev->sim;
    Settings settings = settings_for(*dev);
    settings.self_reinforce_rate = o.self_reinforce_rate;
    // The follower (1.2 MB of tracker) in static storage, as on the car; each session resets it.
    static Follower follower;
    if (o.follow_tracker && res.follows) {
        const auto box = person_box(sim);
        if (!box) {
            res.error = "the person is not in view at the start: no box to start following";
            return res;
        }
        settings.follow.enabled = true;
        settings.follow.start_box = *box;
        res.follow_start_box = *box;
    }
    auto loop = std::make_unique<Loop>(*dev, brain, settings);
    if (settings.follow.enabled) loop->use_follower(follower);
    res.boot = loop->boot();
    if (!res.boot.ok()) {
        res.error = "the car refuses to arm: " + std::string(res.boot.refused);
        return res;
    }
    std::unique_ptr<log::Writer> rec;
    if (!o.record.empty()) {
        rec = std::make_unique<log::Writer>();
        const auto& cam = sim.scenario().camera;
        const Settings& st = settings;
        log::Header h{cam.width,
                      cam.height,
                      static_cast<std::uint8_t>(cam.rgb ? 3 : 1),
                      st.roi_top_row,
                      sim.frame_period_ns(),
                      st.steer_limit_rad,
                      st.max_speed_mps};
        if (!rec->open(o.record, h)) {
            res.error = "cannot write the drive log " + o.record + ".slog";
            return res;
        }
    }
    res.road_width_m =
        sim.scenario().roads.roads.empty() ? 0 : sim.scenario().roads.roads.front().width_m;

    // Snapshots at hand-over, so that the measures cover the autonomous part only.
    bool autonomous = false;
    double t_hand_over = o.teach_s;
    hs::Metrics at_hand_over;
    double sum_offset = 0, n_offset = 0, in_band = 0, n_follow = 0, flagged = 0, n_driving = 0;
    double box_steered = 0, box_iou = 0, n_box = 0;
    // Self-assessment: when the flag was last up while the car drove, and the car's mode before.
    double flag_up_s = -1e9;
    Mode before = Mode::kDisarmed;
    int takeovers = 0, flagged_takeovers = 0;
    std::vector<float> matches, coherences;
    std::vector<bool> near_obstacle(sim.scenario().obstacles.size(), false);
    std::vector<bool> own_pass(sim.scenario().obstacles.size(), false);
    std::uint8_t nav_counter = 0;
    std::uint64_t step = 0;
    if (o.trace) res.trace.reserve(static_cast<std::size_t>((o.teach_s + auto_budget_s) * 31));

    while (true) {
        // The navigator: 10 times a second; from kPriorLeadM before a fork until the car is on
        // a branch, the route plan's branch for it, otherwise no route prior.
        if (o.route_priors && !route.empty() && step % 3 == 0) {
            can::Command c;
            c.speed_limit_mps = sim.scenario().car.max_speed_mps;  // every command has its limit
            if (sim.near_fork(kPriorLeadM))
                c.route = prior_of(route[sim.forks_passed() % route.size()]);
            else if (const std::string side = sim.merge_side(kMergeLeadM); !side.empty())
                c.route = prior_of(side);
            c.counter = nav_counter++ & 15;
            hal::CanFrame f = can::pack(c);
            f.stamp_ns = sim.now_ns();
            dev->can.inject(f);
        }
        const StepRecord r = loop->step();
        ++step;
        if (r.follow_lost && res.follow_lost_s < 0) res.follow_lost_s = sim.now_s();
        if (settings.follow.enabled && r.have_frame && loop->follower()->started() &&
            !r.follow_lost) {
            // The tracked box against where the person's legs and body are (the frame's view).
            if (const auto truth = person_box(sim)) {
                box_iou += double(track::iou(loop->follower()->last().box, *truth));
                n_box += 1;
            }
        }
        if (r.mode == Mode::kFailsafe) ++res.failsafe_steps;
        if (hook) hook(*dev, *loop, r);
        if (rec) {
            if (r.have_frame && loop->frame()) rec->frame(*loop->frame());
            rec->step(r);
            for (const hal::CanFrame& f : loop->can_received()) rec->can(f, false);
            for (const hal::CanFrame& f : loop->can_sent()) rec->can(f, true);
        }
        const double t = sim.now_s();
        const hs::Pose2 pose = sim.vehicle().centre_pose();
        if (o.trace)
            res.trace.push_back({t, pose, r.mode, r.out_steer, r.stick_steer, r.n_modes,
                                 r.chosen_mode, r.mode_steer, r.mode_evidence, r.needs_supervision,
                                 r.match, r.coherence, r.evidence, r.match_flag, r.match_lost,
                                 r.coherence_flag});
        if (!autonomous && t >= o.teach_s) {
            autonomous = true;
            t_hand_over = t;
            at_hand_over = sim.metrics();
        }
        if (autonomous) {
            if (r.predicted) matches.push_back(r.match), coherences.push_back(r.coherence);
            const bool was_auto = before == Mode::kAutoFull || before == Mode::kAutoSteer;
            // The flag counts while the car still drives, not on the take-over's own step.
            const bool car_drives = r.mode == Mode::kAutoFull || r.mode == Mode::kAutoSteer;
            if (car_drives) {  // the share of the time the car drove itself
                n_driving += 1;
                flagged += r.needs_supervision ? 1 : 0;
            }
            if (was_auto && car_drives && r.needs_supervision) flag_up_s = t;
            if (was_auto && r.mode == Mode::kOverride) {  // the person takes over
                ++takeovers;
                if (t - flag_up_s <= 1.0) ++flagged_takeovers;
            }
            if (!sim.scenario().open_area) {
                const hs::RoadPoint p = sim.scenario().roads.nearest(pose.x_m, pose.y_m);
                if (p.road >= 0) sum_offset += std::abs(p.offset_m), n_offset += 1;
            }
            if (const auto who = sim.person(); who && car_drives) {
                const double d = std::hypot((*who)[0] - pose.x_m, (*who)[1] - pose.y_m);
                in_band += std::abs(d - follow_m) <= band_m ? 1 : 0;
                n_follow += 1;
                box_steered += r.followed ? 1 : 0;
            }
            const auto& obstacles = sim.scenario().obstacles;
            for (std::size_t i = 0; i < obstacles.size(); ++i) {
                if (obstacles[i].appear_s > t) continue;
                const double d =
                    std::hypot(obstacles[i].x_m - pose.x_m, obstacles[i].y_m - pose.y_m);
                // A passage is the car's own if nobody else drove while it was near.
                if (d < 1.0 && !near_obstacle[i]) near_obstacle[i] = true, own_pass[i] = true;
                if (near_obstacle[i] && !car_drives) own_pass[i] = false;
                if (near_obstacle[i] && d > 2.0) {
                    near_obstacle[i] = false;
                    ++res.obstacle_passages;
                    res.obstacle_own_passages += own_pass[i] ? 1 : 0;
                }
            }
            const double in_auto_s = t - t_hand_over;
            if (by_laps ? (sim.laps() - at_hand_over.laps >= o.laps || in_auto_s >= auto_budget_s)
                        : in_auto_s >= auto_budget_s)
                break;
        }
        before = r.mode;
        if (t >= sim.scenario().duration_s) break;
    }
    loop->save(sim.now_ns());  // as the car does when it is switched off
    if (rec) {
        res.log_bytes = rec->bytes();
        if (!rec->ok()) res.error = "writing the drive log " + o.record + ".slog failed";
        rec->close();
    }

    const hs::Metrics end = sim.metrics();
    res.teach_s = t_hand_over;
    res.auto_s = end.elapsed_s - t_hand_over;
    res.interventions = end.interventions - at_hand_over.interventions;
    res.autonomy_pct =
        res.auto_s > 0 ? std::max(0.0, (1.0 - res.interventions * 6.0 / res.auto_s) * 100.0) : 0;
    res.mean_abs_offset_m = n_offset > 0 ? sum_offset / n_offset : 0;
    res.offroad_s = end.offroad_s - at_hand_over.offroad_s;
    res.collisions = end.collisions - at_hand_over.collisions;
    res.laps = end.laps - at_hand_over.laps;
    for (std::size_t i = at_hand_over.forks.size(); i < end.forks.size(); ++i) {
        ++res.fork_passages;
        const std::string& planned = route.empty() ? end.forks[i].planned : route[i % route.size()];
        if (!planned.empty() && end.forks[i].taken == planned) ++res.fork_correct;
    }
    res.follow_in_band_pct = n_follow > 0 ? 100.0 * in_band / n_follow : 0;
    res.follow_box_steered_pct = n_follow > 0 ? 100.0 * box_steered / n_follow : 0;
    res.follow_box_iou_mean = n_box > 0 ? box_iou / n_box : 0;
    res.supervision_flag_pct = n_driving > 0 ? 100.0 * flagged / n_driving : 0;
    res.takeovers = takeovers;
    res.flag_recall_pct = takeovers > 0 ? 100.0 * flagged_takeovers / takeovers : 100.0;
    for (auto [values, out] :
         {std::pair{&matches, &res.match_pct}, {&coherences, &res.coherence_pct}}) {
        std::sort(values->begin(), values->end());
        if (values->empty()) continue;
        for (std::size_t i = 0; i < 3; ++i)
            (*out)[i] = static_cast<double>(
                (*values)[std::min(values->size() - 1, values->size() * (1 + 4 * i) / 10)]);
    }
    res.counters = loop->counters();
    res.lessons = res.counters.lessons;
    res.saves = res.counters.saves;

    if (o.trace) {
        std::vector<hs::Pose2> path;
        std::vector<cv::Scalar> colours;
        path.reserve(res.trace.size());
        colours.reserve(res.trace.size());
        for (const TracePoint& p : res.trace) {
            path.push_back(p.pose);
            colours.push_back(mode_colour(p.mode));
        }
        res.map = hs::top_down_map(
            sim, path, colours,
            res.scenario + ": teach blue, auto green, override red, failsafe yellow");
        res.linkage = cv::Mat(config::kSteerChannels, config::kInputs, CV_64F);
        for (int k = 0; k < config::kSteerChannels; ++k)
            for (int j = 0; j < config::kInputs; ++j)
                res.linkage.at<double>(k, j) = static_cast<double>(brain.steer.linkage(k, j));
    }
    return res;
}

}  // namespace solar::drive::host_sim
