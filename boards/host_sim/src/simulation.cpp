// Lockstep simulation: 240 Hz physics, frames at the camera rate, teacher and metrics per frame.
#include "solar/host_sim/simulation.hpp"

#include <algorithm>
#include <cmath>

namespace solar::host_sim {
namespace {

Pose2 start_pose(const Scenario& sc) {
    if (sc.car.start) return *sc.car.start;
    return sc.roads.roads.front().pose_at(0);
}

}  // namespace

Simulation::Simulation(Scenario sc, bool render_frames)
    : sc_(std::move(sc)),
      ground_(std::make_unique<Ground>(sc_)),
      renderer_(sc_.camera, render_frames),  // a helper thread only for one that renders
      car_(sc_.car, start_pose(sc_)),
      teacher_(sc_, car_, sc_.seed * 31 + 7),
      tracker_(sc_.roads, car_.state().pose.x_m, car_.state().pose.y_m),
      render_(render_frames),
      frame_period_ns_(static_cast<hal::StampNs>(std::llround(1e9 / sc_.camera.fps))) {
    frame_.assign(
        static_cast<std::size_t>(sc_.camera.width * sc_.camera.height * (sc_.camera.rgb ? 3 : 1)),
        0);
    path_.reserve(static_cast<std::size_t>(sc_.duration_s * sc_.camera.fps) + 16);
    touching_.assign(sc_.obstacles.size(), false);
    uprights_.reserve(sc_.obstacles.size() + 1);
    lighting_gain_ = sc_.lighting.gain;
    if (sc_.person) {
        const auto& path = sc_.person->path;
        for (std::size_t i = 0; i < path.size(); ++i) {
            const auto& a = path[i];
            const auto& b = path[(i + 1) % path.size()];
            person_loop_m_ += std::hypot(b[0] - a[0], b[1] - a[1]);
        }
    }
    on_frame();
}

std::optional<std::array<double, 2>> Simulation::person() const {
    if (!sc_.person) return std::nullopt;
    const auto& path = sc_.person->path;
    // Walks the path and back along the closing leg, at constant speed.
    if (!(person_loop_m_ > 0)) return path.front();  // a path whose points all coincide
    double d = std::fmod(now_s() * sc_.person->speed_mps, person_loop_m_);
    for (std::size_t i = 0; i < path.size(); ++i) {
        const auto& a = path[i];
        const auto& b = path[(i + 1) % path.size()];
        const double len = std::hypot(b[0] - a[0], b[1] - a[1]);
        if (d <= len && len > 0)
            return std::array<double, 2>{a[0] + (b[0] - a[0]) * d / len,
                                         a[1] + (b[1] - a[1]) * d / len};
        d -= len;
    }
    return path.front();
}

LightState Simulation::light() const {
    LightState l;
    const Lighting& s = sc_.lighting;
    l.gain =
        lighting_gain_ *
        (1.0 + s.drift_amplitude * std::sin(2 * 3.14159265358979 * now_s() / s.drift_period_s));
    l.shadows = s.shadows;
    return l;
}

void Simulation::set_servo(hal::Channel c, hal::PulseUs p) {
    const hal::PulseCalibration& cal = servo_cal_[hal::index(c)];
    servo_pulse_[hal::index(c)] = p;
    const double u = cal.to_normalised(p);
    if (c == hal::Channel::kSteering) {
        pending_steer_ = u * sc_.car.steer_limit_rad;
    } else {
        pending_speed_ = std::max(0.0, u) * sc_.car.max_speed_mps;
    }
    car_.command(pending_steer_, pending_speed_);
}

void Simulation::charge_step_cost() {
    if (step_cost_ns_ <= 0 || charged_seq_ == frame_seq_) return;
    charged_seq_ = frame_seq_;
    advance_to(now_ns_ + step_cost_ns_);
}

void Simulation::render_view(std::uint8_t* out, bool rgb) const {
    renderer_.render(*ground_, car_.camera_pose(), uprights_, light(),
                     frame_seq_ + sc_.seed * 1000003ULL, rgb, out);
}

void Simulation::on_frame() {
    const double t = now_s();
    // The latest lighting event that has happened wins, whatever its order in the file.
    double latest_s = -1;
    for (const Event& e : sc_.events) {
        const double hand_over_s = sc_.teacher.hand_over_s;
        if (e.after_hand_over && hand_over_s < 0) continue;  // never handed over: never happens
        const double at_s = e.at_s + (e.after_hand_over ? hand_over_s : 0.0);
        if (e.lighting_gain && t >= at_s && at_s >= latest_s) {
            lighting_gain_ = *e.lighting_gain;
            latest_s = at_s;
        }
    }

    uprights_.clear();
    for (const Obstacle& o : sc_.obstacles) {
        if (t < o.appear_s) continue;
        Upright u;
        u.shape = o.kind == Obstacle::Kind::kCone ? Upright::Shape::kCone : Upright::Shape::kBox;
        u.x_m = o.x_m, u.y_m = o.y_m, u.radius_m = o.radius_m, u.height_m = o.height_m;
        if (o.kind == Obstacle::Kind::kBox) u.bgr[0] = 60, u.bgr[1] = 120, u.bgr[2] = 170;
        uprights_.push_back(u);
    }
    const auto who = person();
    if (who) {
        Upright u;
        u.shape = Upright::Shape::kPerson;
        u.x_m = (*who)[0], u.y_m = (*who)[1];
        u.radius_m = sc_.person->radius_m, u.height_m = sc_.person->height_m;
        u.bgr[0] = 170, u.bgr[1] = 60, u.bgr[2] = 40;
        uprights_.push_back(u);
    }

    if (render_ && !camera_stalled_) {
        render_view(frame_.data(), sc_.camera.rgb);
        ++frame_seq_;
        frame_stamp_ns_ = now_ns_;
    }
    teacher_.update(t, car_, who ? &*who : nullptr);
    alternatives_ = teacher_.alternatives(car_, kForkAheadM, kObstacleAheadM);
    if (!rc_frozen_) rc_ = teacher_.rc(now_ns_);
    if (rc_lost_) rc_.valid = false;

    // Metrics, sampled per frame.
    const Pose2 c = car_.centre_pose();
    const RoadPoint p = tracker_.update(c.x_m, c.y_m);
    on_road_ = p;
    if (!sc_.open_area && p.road >= 0) {
        const bool on_any = sc_.roads.on_road(c.x_m, c.y_m, -sc_.car.width_m / 2);
        if (!on_any) offroad_s_ += static_cast<double>(frame_period_ns_) * 1e-9;
        sum_abs_offset_ += std::abs(p.offset_m);
        max_abs_offset_ = std::max(max_abs_offset_, std::abs(p.offset_m));
        sum_abs_herr_ += std::abs(wrap_angle(c.heading_rad - p.heading_rad));
        samples_ += 1;
    }
    for (std::size_t i = 0; i < sc_.obstacles.size(); ++i) {
        const Obstacle& o = sc_.obstacles[i];
        const bool touch = t >= o.appear_s && std::hypot(o.x_m - c.x_m, o.y_m - c.y_m) <
                                                  o.radius_m + Obstacle::kCarReachM;
        if (touch && !touching_[i]) ++collisions_;
        touching_[i] = touch;
    }
    if (who) {
        const double d = std::hypot((*who)[0] - c.x_m, (*who)[1] - c.y_m);
        follow_sum_ += d;
        if (std::abs(d - sc_.teacher.follow_m) <= sc_.teacher.follow_band_m) follow_in_band_ += 1;
    }
    if (path_.size() < path_.capacity()) path_.push_back(car_.state().pose);
}

void Simulation::advance_to(hal::StampNs t_ns) {
    while (now_ns_ + kPhysicsStepNs <= t_ns) {
        const double before_x = car_.state().pose.x_m, before_y = car_.state().pose.y_m;
        car_.step(static_cast<double>(kPhysicsStepNs) * 1e-9);
        distance_m_ +=
            std::hypot(car_.state().pose.x_m - before_x, car_.state().pose.y_m - before_y);
        now_ns_ += kPhysicsStepNs;
        if (now_ns_ >= next_frame_ns_ + frame_period_ns_) {
            next_frame_ns_ += frame_period_ns_;
            on_frame();
        }
    }
}

Metrics Simulation::metrics() const {
    Metrics m;
    m.elapsed_s = now_s();
    m.distance_m = distance_m_;
    if (samples_ > 0) {
        m.mean_abs_offset_m = sum_abs_offset_ / samples_;
        m.mean_abs_heading_err_rad = sum_abs_herr_ / samples_;
    }
    m.max_abs_offset_m = max_abs_offset_;
    m.offroad_s = offroad_s_;
    m.collisions = collisions_;
    m.laps = tracker_.laps();
    m.interventions = teacher_.interventions();
    m.autonomy_pct = m.elapsed_s > 0 ? (1.0 - m.interventions * 6.0 / m.elapsed_s) * 100.0 : 100.0;
    const auto& taken = tracker_.branches();
    const auto& planned = teacher_.decided();
    for (std::size_t i = 0; i < taken.size(); ++i) {
        ForkPassage f;
        f.taken = taken[i];
        f.planned = i < planned.size() ? planned[i] : std::string();
        m.forks.push_back(f);
    }
    const double frames = static_cast<double>(path_.size());
    if (sc_.person && frames > 0) {
        m.follow_in_band_share = follow_in_band_ / frames;
        m.mean_follow_distance_m = follow_sum_ / frames;
    }
    return m;
}

bool Simulation::near_fork(double within_m) const {
    if (tracker_.undecided()) return true;
    if (on_road_.road < 0) return false;
    const auto& roads = sc_.roads.roads;
    const Road& r = roads[static_cast<std::size_t>(on_road_.road)];
    const double to_end_m = r.length_m() - on_road_.s_m;
    if (r.is_fork()) return to_end_m <= within_m;
    // Through the joint to a fork on the next road, unless another road merges there: the
    // car is then finishing a merge, and a branch named for the fork after it would pull the
    // car towards the joining road (as a navigator says "after the merge, keep left").
    for (const auto& [label, next] : r.next) {
        const Road& n = roads[static_cast<std::size_t>(next)];
        if (n.is_fork() && to_end_m + n.length_m() <= within_m && sc_.roads.predecessors(next) == 1)
            return true;
    }
    return false;
}

std::string Simulation::merge_side(double within_m) const {
    if (on_road_.road < 0) return {};
    const auto& roads = sc_.roads.roads;
    const Road& r = roads[static_cast<std::size_t>(on_road_.road)];
    if (r.next.size() != 1 || r.length_m() - on_road_.s_m > within_m) return {};
    const int joined = r.next.front().second;
    if (sc_.roads.predecessors(joined) < 2) return {};
    // Bearings from where the approach starts, so the answer holds for the whole approach.
    const Pose2 from = r.pose_at(std::max(0.0, r.length_m() - within_m));
    const auto bearing_rad = [&](const Pose2& p) {
        return wrap_angle(std::atan2(p.y_m - from.y_m, p.x_m - from.x_m) - from.heading_rad);
    };
    constexpr double kLookM = 1.5;  // how far past the joint each way is taken
    const Road& on = roads[static_cast<std::size_t>(joined)];
    const double way_on_rad = bearing_rad(on.pose_at(std::min(kLookM, on.length_m())));
    int left = 0, right = 0;
    for (std::size_t i = 0; i < roads.size(); ++i) {
        if (static_cast<int>(i) == on_road_.road) continue;
        for (const auto& [label, next] : roads[i].next) {
            if (next != joined) continue;
            const double back_rad =
                bearing_rad(roads[i].pose_at(std::max(0.0, roads[i].length_m() - kLookM)));
            (way_on_rad > back_rad ? left : right) += 1;
        }
    }
    if (left > 0 && right == 0) return "left";
    if (right > 0 && left == 0) return "right";
    return {};  // other roads join on both sides: no one side to name
}

}  // namespace solar::host_sim
