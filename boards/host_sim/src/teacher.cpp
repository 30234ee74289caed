// The simulated teacher: pure pursuit on the road graph with speed control, route plan,
// obstacle passing, person following, reaction delay and noise, and the safety driver.
#include "solar/host_sim/teacher.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <utility>

namespace solar::host_sim {

// ---- RoadTracker ------------------------------------------------------------------------

RoadTracker::RoadTracker(const RoadNetwork& net, double x, double y) : net_(net) {
    const RoadPoint p = net.nearest(x, y);
    road_ = p.road < 0 ? 0 : p.road;
    hint_ = static_cast<long>(p.index);
    branches_.reserve(4096);  // no allocation while driving (until 4096 forks)
}

void RoadTracker::enter(int road) {
    if (road == 0) ++laps_;
    road_ = road;
    hint_ = 0;
}

RoadPoint RoadTracker::update(double x, double y, int forced_next) {
    const Road& r = net_.roads[static_cast<std::size_t>(road_)];
    if (pending_fork_ >= 0) {
        // Past a fork: follow the branch the car is nearest to until one is clearly it.
        const Road& fork = net_.roads[static_cast<std::size_t>(pending_fork_)];
        RoadPoint best;
        double second = 1e300;
        for (const auto& [label, idx] : fork.next) {
            const RoadPoint p = net_.nearest_on(idx, x, y);
            if (best.road < 0 || p.distance_m < best.distance_m) {
                if (best.road >= 0) second = best.distance_m;
                best = p;
            } else {
                second = std::min(second, p.distance_m);
            }
        }
        const double width = net_.roads[static_cast<std::size_t>(best.road)].width_m;
        if (second - best.distance_m > 0.5 * width || best.s_m > 4.0) {
            for (const auto& [label, idx] : fork.next)
                if (idx == best.road) branches_.push_back(label);
            pending_fork_ = -1;
            enter(best.road);
            hint_ = static_cast<long>(best.index);
        }
        return best;
    }
    RoadPoint p = net_.nearest_on(road_, x, y, hint_, 60);
    hint_ = static_cast<long>(p.index);
    const bool at_end = p.index + 1 >= r.samples.size() && p.s_m >= r.length_m() - 1e-6;
    if (at_end && !r.next.empty()) {
        if (r.is_fork() && forced_next < 0) {
            pending_fork_ = road_;
            return p;
        }
        int next = r.next.front().second;
        if (r.is_fork()) {
            next = forced_next;
            for (const auto& [label, idx] : r.next)
                if (idx == forced_next) branches_.push_back(label);
        }
        enter(next);
        p = net_.nearest_on(road_, x, y, 0, 60);
        hint_ = static_cast<long>(p.index);
    }
    return p;
}

// ---- Teacher ----------------------------------------------------------------------------

Teacher::Teacher(const Scenario& sc, const Vehicle& car, std::uint64_t seed)
    : sc_(sc),
      spec_(sc.teacher),
      tracker_(sc.roads, car.state().pose.x_m, car.state().pose.y_m),
      rng_(seed) {
    for (const Obstacle& o : sc.obstacles) {
        const RoadPoint p = sc.roads.nearest(o.x_m, o.y_m);
        obstacles_.push_back({p.road, p.s_m, p.offset_m, o.radius_m, o.appear_s, 0});
    }
    const auto n =
        static_cast<std::size_t>(std::max(1L, std::lround(spec_.reaction_s * sc.camera.fps)));
    delay_.assign(n, DriveCommand{});
    safety_ = spec_.mode == TeacherSpec::Mode::kSafety;
    active_ = !safety_;
    decided_.reserve(4096);
}

std::string Teacher::choose_branch(const Road& fork) {
    std::string label;
    if (!spec_.route.empty()) {
        label = spec_.route[decided_.size() % spec_.route.size()];
    } else {
        std::uniform_int_distribution<std::size_t> pick(0, fork.next.size() - 1);
        label = fork.next[pick(rng_)].first;
    }
    bool exists = false;
    for (const auto& [l, idx] : fork.next) exists = exists || l == label;
    if (!exists) label = fork.next.front().first;  // the plan names a branch this fork lacks
    decided_.push_back(label);
    return label;
}

void Teacher::keep_to_the_cars_side(const Vehicle& car) {
    // Taking over near an obstacle, a person passes it on the side the car is heading for
    // rather than crossing in front of it.
    const VehicleState& st = car.state();
    const RoadPoint here = sc_.roads.nearest(st.pose.x_m, st.pose.y_m);
    const double herr = wrap_angle(st.pose.heading_rad - here.heading_rad);
    for (ObstacleOnRoad& o : obstacles_) {
        if (t_s_ < o.appear_s || o.road != here.road) continue;
        const double d = o.s_m - here.s_m;
        if (d <= 0 || d >= 8) continue;
        const double lateral_m = here.offset_m + std::sin(herr) * d - o.offset_m;  // there
        if (std::abs(lateral_m) > 0.02) o.side = lateral_m > 0 ? 1 : -1;
    }
}

double Teacher::obstacle_offset(double target_ahead_m, double car_s_m) {
    const int road = tracker_.road();
    const double len = sc_.roads.roads[static_cast<std::size_t>(road)].length_m();
    double offset = 0;
    for (ObstacleOnRoad& o : obstacles_) {
        if (t_s_ < o.appear_s) continue;
        double d;  // along the path from the car to the obstacle
        if (o.road == road)
            d = o.s_m - car_s_m;
        else if (o.road == next_road_ && next_of_ == road)
            d = len - car_s_m + o.s_m;
        else
            continue;
        if (d < -3 || d > 8) continue;
        if (o.side == 0) {
            if (std::abs(o.offset_m) > 0.1) {
                o.side = o.offset_m > 0 ? -1 : 1;
            } else {
                o.side = std::bernoulli_distribution(0.5)(rng_) ? 1 : -1;
            }
        }
        const double clear = o.radius_m + sc_.car.width_m / 2 + 0.18;
        // dt: from the target point to the obstacle
        offset += pass_weight(d - target_ahead_m) * (o.offset_m + o.side * clear);
    }
    return offset;
}

double Teacher::pass_weight(double dt) {
    auto smooth = [](double a) {
        a = std::clamp(a, 0.0, 1.0);
        return a * a * (3 - 2 * a);
    };
    if (dt > 1.0) return smooth((3.2 - dt) / 2.2);
    if (dt > -0.8) return 1;
    return smooth((dt + 2.4) / 1.6);
}

namespace {

// Pure pursuit's steering angle towards target.
double pursuit_steer(const Vehicle& car, const Pose2& target) {
    const VehicleState& st = car.state();
    const double dx = target.x_m - st.pose.x_m, dy = target.y_m - st.pose.y_m;
    const double alpha = wrap_angle(std::atan2(dy, dx) - st.pose.heading_rad);
    const double dist = std::max(0.2, std::hypot(dx, dy));
    return std::atan(2.0 * car.spec().wheelbase_m * std::sin(alpha) / dist);
}

// The pose s_m along a path of successive roads (the first from its start), shifted lateral_m to
// the left; past the last road's end, its end.
Pose2 along(const RoadNetwork& net, std::initializer_list<int> path, double s_m, double lateral_m) {
    const Road* on = nullptr;
    for (const int road : path) {
        if (road < 0) continue;
        on = &net.roads[static_cast<std::size_t>(road)];
        if (s_m <= on->length_m()) break;
        s_m -= on->length_m();
    }
    Pose2 p = on->pose_at(std::min(s_m, on->length_m()));
    p.x_m -= lateral_m * std::sin(p.heading_rad);
    p.y_m += lateral_m * std::cos(p.heading_rad);
    return p;
}

}  // namespace

Alternatives Teacher::alternatives(const Vehicle& car, double fork_within_m,
                                   double obstacle_within_m) const {
    Alternatives a;
    if (tracker_.undecided()) return a;  // past a fork's end: the branch is taken
    const VehicleState& st = car.state();
    const auto& roads = sc_.roads.roads;
    const int road = tracker_.road();
    const Road& r = roads[static_cast<std::size_t>(road)];
    const RoadPoint here = sc_.roads.nearest_on(road, st.pose.x_m, st.pose.y_m);
    const double ld = spec_.lookahead_m + 0.25 * st.speed_mps;  // as lane_command looks
    const double to_end = r.length_m() - here.s_m;

    // A fork: this road, or the one after it.
    int fork = -1;
    double to_fork = 0;
    if (r.is_fork()) {
        fork = road, to_fork = to_end;
    } else if (r.next.size() == 1) {
        const int n = r.next.front().second;
        if (roads[static_cast<std::size_t>(n)].is_fork())
            fork = n, to_fork = to_end + roads[static_cast<std::size_t>(n)].length_m();
    }
    if (fork >= 0 && to_fork <= fork_within_m) {
        a.kind = Alternatives::Kind::kFork;
        a.distance_m = to_fork;
        for (const auto& [label, branch] : roads[static_cast<std::size_t>(fork)].next) {
            if (a.count == static_cast<int>(a.steer_rad.size())) break;
            const Pose2 t =
                along(sc_.roads, {road, fork == road ? -1 : fork, branch}, here.s_m + ld, 0);
            a.steer_rad[static_cast<std::size_t>(a.count++)] = pursuit_steer(car, t);
        }
        return a;
    }

    // An obstacle on this road or the next one the teacher drives.
    const int next = next_of_ == road && next_road_ >= 0
                         ? next_road_
                         : (r.next.size() == 1 ? r.next.front().second : -1);
    auto ahead = [&](const ObstacleOnRoad& o) {  // along the path from the car; NaN: not on it
        if (o.road == road) return o.s_m - here.s_m;
        if (o.road == next) return to_end + o.s_m;
        return std::nan("");
    };
    const ObstacleOnRoad* pass = nullptr;
    double pass_d = 0;
    for (const ObstacleOnRoad& o : obstacles_) {
        const double d = ahead(o);
        if (t_s_ < o.appear_s || !(d >= -0.5 && d <= obstacle_within_m)) continue;
        if (!pass || d < pass_d) pass = &o, pass_d = d;
    }
    if (!pass) return a;
    a.kind = Alternatives::Kind::kObstacle;
    a.distance_m = pass_d;
    // As obstacle_offset decides: an obstacle off the centre is passed where the room is.
    std::array<int, 2> sides{1, -1};
    int n_sides = 2;
    if (std::abs(pass->offset_m) > 0.1) sides[0] = pass->offset_m > 0 ? -1 : 1, n_sides = 1;
    for (int i = 0; i < n_sides; ++i) {
        double lateral = 0;
        for (const ObstacleOnRoad& o : obstacles_) {
            const double d = ahead(o);
            if (t_s_ < o.appear_s || !(d >= -3 && d <= 8)) continue;
            const int side = &o == pass ? sides[static_cast<std::size_t>(i)] : o.side;
            const double clear = o.radius_m + sc_.car.width_m / 2 + 0.18;
            lateral += pass_weight(d - ld) * (o.offset_m + side * clear);
        }
        a.steer_rad[static_cast<std::size_t>(a.count++)] =
            pursuit_steer(car, along(sc_.roads, {road, next}, here.s_m + ld, lateral));
    }
    return a;
}

DriveCommand Teacher::lane_command(const Vehicle& car) {
    const VehicleState& st = car.state();
    const RoadPoint here =
        tracker_.update(st.pose.x_m, st.pose.y_m, next_of_ == tracker_.road() ? next_road_ : -1);
    if (next_of_ != tracker_.road()) next_road_ = -1, next_of_ = -1;
    const int road = tracker_.road();
    const Road& r = sc_.roads.roads[static_cast<std::size_t>(road)];
    // Steering round an obstacle they took over for, a person looks half as far ahead: a
    // pursuit point further on cuts the bend, on its outside towards the obstacle.
    const double ld = (evading_ ? 0.5 : 1.0) * spec_.lookahead_m + 0.25 * st.speed_mps;

    // Walk ld along the path, deciding the next road when the walk leaves this one.
    double s = here.s_m + ld;
    const Road* on = &r;
    bool dead_end = false;
    double max_k = 0;
    for (double probe = here.s_m; probe <= here.s_m + ld + 1.5; probe += 0.25) {
        const double sp = probe <= r.length_m() ? probe : probe - r.length_m();
        const Road& pr = probe <= r.length_m() || next_road_ < 0
                             ? r
                             : sc_.roads.roads[static_cast<std::size_t>(next_road_)];
        const auto idx =
            std::min(pr.samples.size() - 1, static_cast<std::size_t>(std::max(0.0, sp) / 0.05));
        max_k = std::max(max_k, std::abs(pr.samples[idx].curvature_1pm));
    }
    if (s > r.length_m()) {
        if (r.next.empty()) {
            s = r.length_m();
            dead_end = true;
        } else {
            if (next_of_ != road) {
                int n = r.next.front().second;
                if (r.is_fork()) {
                    const std::string label = choose_branch(r);
                    for (const auto& [l, idx] : r.next)
                        if (l == label) n = idx;
                }
                next_road_ = n, next_of_ = road;
            }
            s -= r.length_m();
            on = &sc_.roads.roads[static_cast<std::size_t>(next_road_)];
            s = std::min(s, on->length_m());
        }
    }
    Pose2 target = on->pose_at(s);
    const double lateral = obstacle_offset(ld, here.s_m);
    target.x_m -= lateral * std::sin(target.heading_rad);
    target.y_m += lateral * std::cos(target.heading_rad);

    DriveCommand c;
    c.steer_rad = pursuit_steer(car, target);
    c.speed_mps = spec_.speed_mps;
    if (max_k > 1e-6) c.speed_mps = std::min(c.speed_mps, std::sqrt(spec_.lat_accel_mps2 / max_k));
    if (dead_end)
        c.speed_mps = std::min(c.speed_mps, std::max(0.0, (r.length_m() - here.s_m - 0.5)));
    return c;
}

DriveCommand Teacher::follow_command(const Vehicle& car,
                                     const std::array<double, 2>& person) const {
    const VehicleState& st = car.state();
    const Pose2 cam = car.centre_pose();
    const double dx = person[0] - st.pose.x_m, dy = person[1] - st.pose.y_m;
    const double alpha = wrap_angle(std::atan2(dy, dx) - st.pose.heading_rad);
    const double dist = std::hypot(person[0] - cam.x_m, person[1] - cam.y_m);
    DriveCommand c;
    c.steer_rad = std::atan(2.0 * car.spec().wheelbase_m * std::sin(alpha) / std::max(0.5, dist));
    // Match the person's pace, closing the gap to the following distance.
    c.speed_mps =
        std::clamp(person_speed_mps_ + 1.5 * (dist - spec_.follow_m), 0.0, spec_.speed_mps + 0.8);
    if (std::abs(alpha) > 1.2) c.speed_mps = std::min(c.speed_mps, 0.4);  // turn towards first
    return c;
}

void Teacher::update(double t_s, const Vehicle& car, const std::array<double, 2>* person) {
    const double dt = t_s - t_s_;
    t_s_ = t_s;
    if (person && dt > 0) {
        if (have_person_) {
            const double v =
                std::hypot((*person)[0] - last_person_[0], (*person)[1] - last_person_[1]) / dt;
            person_speed_mps_ += 0.2 * (v - person_speed_mps_);
        }
        last_person_ = *person;
        have_person_ = true;
    }
    DriveCommand ideal = spec_.mode == TeacherSpec::Mode::kFollow && person
                             ? follow_command(car, *person)
                             : lane_command(car);

    if (spec_.hand_over_s >= 0 && t_s >= spec_.hand_over_s) safety_ = true;
    if (safety_) {
        // Watch the car; take over before it gets into trouble, hand back once calm.
        const bool obstacle = spec_.mode != TeacherSpec::Mode::kFollow && obstacle_ahead(car);
        if (!intervening_ && (obstacle || in_danger(car, person))) {
            intervening_ = true;
            evading_ = obstacle;
            ++interventions_;
            calm_s_ = 0;
            keep_to_the_cars_side(car);
        } else if (intervening_) {
            calm_s_ = calm(car, person) ? calm_s_ + dt : 0;
            if (calm_s_ > 1.0) intervening_ = evading_ = false;
        }
        active_ = intervening_;
        // Taking over for an obstacle, a person also slows down to have time to steer round.
        if (intervening_ && obstacle) ideal.speed_mps = std::min(ideal.speed_mps, 0.5);
    }

    // Reaction delay: what the teacher decides now reaches the sticks a little later.
    ideal_ = ideal;
    delay_[delay_head_] = ideal;
    delay_head_ = (delay_head_ + 1) % delay_.size();
    DriveCommand c = delay_[delay_head_];
    if (spec_.steer_noise_rad > 0 && dt > 0) {
        const double a = std::exp(-dt / spec_.noise_tau_s);
        noise_ = a * noise_ + std::sqrt(1 - a * a) * spec_.steer_noise_rad *
                                  std::normal_distribution<double>(0, 1)(rng_);
        c.steer_rad += noise_;
    }
    if (!active_) c = {};
    out_ = c;
}

namespace {

// Distance from the car's centre to the person, and the person's bearing from its heading.
std::pair<double, double> person_seen(const Vehicle& car, const std::array<double, 2>& person) {
    const VehicleState& st = car.state();
    const Pose2 cam = car.centre_pose();
    return {std::hypot(person[0] - cam.x_m, person[1] - cam.y_m),
            wrap_angle(std::atan2(person[1] - st.pose.y_m, person[0] - st.pose.x_m) -
                       st.pose.heading_rad)};
}

constexpr double kObstacleHorizonS = 1.0;  // how far ahead the safety driver watches for obstacles

}  // namespace

bool Teacher::in_danger(const Vehicle& car, const std::array<double, 2>* person) const {
    const VehicleState& st = car.state();
    if (spec_.mode == TeacherSpec::Mode::kFollow) {
        if (!person) return false;
        const auto [dist, bearing] = person_seen(car, *person);
        return dist < spec_.follow_m - 0.9 || dist > spec_.follow_m + 2.0 ||
               std::abs(bearing) > 0.9;
    }
    const RoadPoint p = sc_.roads.nearest(st.pose.x_m, st.pose.y_m);
    const double half =
        p.road >= 0 ? sc_.roads.roads[static_cast<std::size_t>(p.road)].width_m / 2 : 1;
    const double herr = wrap_angle(st.pose.heading_rad - p.heading_rad);
    const double predicted = std::abs(p.offset_m + std::sin(herr) * st.speed_mps * 0.4);
    return predicted + sc_.car.width_m / 2 > half - 0.03;
}

bool Teacher::obstacle_ahead(const Vehicle& car) const {
    // An obstacle in the way within the next second (at least 1 m), on the arc the car's wheels
    // are on now: a careful person does not wait until it is too late to steer round.
    const VehicleState& st = car.state();
    const double curvature_1pm = std::tan(st.steer_rad) / car.spec().wheelbase_m;
    const double reach_m = std::max(1.0, st.speed_mps * kObstacleHorizonS);
    const Pose2 c = car.centre_pose();  // collisions are judged from the car's centre
    for (double d = 0; d <= reach_m + 1e-9; d += 0.1) {
        const double h = c.heading_rad + curvature_1pm * d / 2;  // mean heading over d
        const double ax = c.x_m + std::cos(h) * d, ay = c.y_m + std::sin(h) * d;
        for (const Obstacle& o : sc_.obstacles)
            if (t_s_ >= o.appear_s &&
                std::hypot(o.x_m - ax, o.y_m - ay) < o.radius_m + Obstacle::kCarReachM + 0.05)
                return true;
    }
    return false;
}

bool Teacher::calm(const Vehicle& car, const std::array<double, 2>* person) const {
    const VehicleState& st = car.state();
    if (spec_.mode == TeacherSpec::Mode::kFollow) {
        if (!person) return true;
        const auto [dist, bearing] = person_seen(car, *person);
        return std::abs(dist - spec_.follow_m) < spec_.follow_band_m && std::abs(bearing) < 0.2;
    }
    const RoadPoint p = sc_.roads.nearest(st.pose.x_m, st.pose.y_m);
    const double herr = wrap_angle(st.pose.heading_rad - p.heading_rad);
    return std::abs(p.offset_m) < 0.1 && std::abs(herr) < 0.15;
}

hal::RcSample Teacher::rc(hal::StampNs stamp_ns) const {
    hal::RcSample s;
    const hal::PulseCalibration cal = stick_calibration();
    for (auto& p : s.pulse) p = cal.centre;
    if (spec_.hand_over_s >= 0) {  // the mode switch, channel 2
        s.pulse[2].us = t_s_ < 0.3 ? 1000 : (t_s_ < spec_.hand_over_s ? 1500 : 2000);
    }
    if (active_) {
        s.pulse[0] = cal.from_normalised(out_.steer_rad / sc_.car.steer_limit_rad);
        s.pulse[1] = cal.from_normalised(out_.speed_mps / sc_.car.max_speed_mps);
    }
    s.valid = true;
    s.stamp_ns = stamp_ns;
    return s;
}

}  // namespace solar::host_sim
