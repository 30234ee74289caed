// Road centre lines from straights and arcs, and nearest-point queries on them.
#include "solar/host_sim/road.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace solar::host_sim {

double wrap_angle(double a) {
    a = std::fmod(a + std::numbers::pi, 2 * std::numbers::pi);
    if (a < 0) a += 2 * std::numbers::pi;
    return a - std::numbers::pi;
}

std::vector<RoadSample> sample_segments(Pose2 start, const std::vector<Segment>& segs,
                                        double step_m) {
    std::vector<RoadSample> out;
    double s = 0, x = start.x_m, y = start.y_m, h = start.heading_rad;
    out.push_back({0, x, y, h, 0.0});
    for (const Segment& seg : segs) {
        const double len = seg.kind == Segment::Kind::kStraight
                               ? seg.length_m
                               : std::abs(seg.angle_rad) * seg.radius_m;
        const double k = seg.kind == Segment::Kind::kStraight
                             ? 0.0
                             : (seg.angle_rad >= 0 ? 1.0 : -1.0) / seg.radius_m;
        const int n = std::max(1, static_cast<int>(std::ceil(len / step_m)));
        const double ds = len / n;
        const double x0 = x, y0 = y, h0 = h;
        for (int i = 1; i <= n; ++i) {
            const double d = ds * i;
            if (k == 0.0) {
                x = x0 + d * std::cos(h0);
                y = y0 + d * std::sin(h0);
                h = h0;
            } else {
                h = h0 + k * d;
                x = x0 + (std::sin(h) - std::sin(h0)) / k;
                y = y0 - (std::cos(h) - std::cos(h0)) / k;
            }
            out.push_back({s + d, x, y, h, k});
        }
        s += len;
    }
    return out;
}

Pose2 Road::pose_at(double s_m) const {
    if (samples.empty()) return {};
    const auto it = std::lower_bound(samples.begin(), samples.end(), s_m,
                                     [](const RoadSample& r, double s) { return r.s_m < s; });
    const RoadSample& r = it == samples.end() ? samples.back() : *it;
    return {r.x_m, r.y_m, r.heading_rad};
}

int RoadNetwork::find(const std::string& id) const {
    for (std::size_t i = 0; i < roads.size(); ++i)
        if (roads[i].id == id) return static_cast<int>(i);
    return -1;
}

int RoadNetwork::predecessors(int road) const {
    int n = 0;
    for (const Road& r : roads)
        for (const auto& [label, next] : r.next) n += next == road ? 1 : 0;
    return n;
}

RoadPoint RoadNetwork::nearest_on(int road, double x, double y, long hint, long window) const {
    RoadPoint best;
    if (road < 0 || static_cast<std::size_t>(road) >= roads.size()) return best;
    const auto& smp = roads[static_cast<std::size_t>(road)].samples;
    if (smp.empty()) return best;
    const long n = static_cast<long>(smp.size());
    long lo = 0, hi = n - 1;
    if (hint >= 0) lo = std::max(0L, hint - window), hi = std::min(n - 1, hint + window);
    double best_d2 = 1e300;
    long bi = lo;
    for (long i = lo; i <= hi; ++i) {
        const double dx = x - smp[static_cast<std::size_t>(i)].x_m,
                     dy = y - smp[static_cast<std::size_t>(i)].y_m;
        const double d2 = dx * dx + dy * dy;
        if (d2 < best_d2) best_d2 = d2, bi = i;
    }
    const RoadSample& r = smp[static_cast<std::size_t>(bi)];
    const double dx = x - r.x_m, dy = y - r.y_m;
    const double along = dx * std::cos(r.heading_rad) + dy * std::sin(r.heading_rad);
    const double lateral = -dx * std::sin(r.heading_rad) + dy * std::cos(r.heading_rad);
    best.road = road;
    best.index = static_cast<std::size_t>(bi);
    best.s_m = std::clamp(r.s_m + along, 0.0, roads[static_cast<std::size_t>(road)].length_m());
    best.offset_m = lateral;
    best.heading_rad = r.heading_rad;
    // Past either end of a road that leads nowhere there, the distance grows along it too.
    const bool before = bi == 0 && along < 0, after = bi == n - 1 && along > 0;
    best.distance_m = (before || after) ? std::hypot(along, lateral) : std::abs(lateral);
    return best;
}

RoadPoint RoadNetwork::nearest(double x, double y) const {
    RoadPoint best;
    for (std::size_t i = 0; i < roads.size(); ++i) {
        const RoadPoint p = nearest_on(static_cast<int>(i), x, y);
        const double rel = p.distance_m - roads[i].width_m / 2;
        const double best_rel =
            best.road < 0
                ? 1e300
                : best.distance_m - roads[static_cast<std::size_t>(best.road)].width_m / 2;
        if (rel < best_rel) best = p;
    }
    return best;
}

bool RoadNetwork::on_road(double x, double y, double margin_m) const {
    for (std::size_t i = 0; i < roads.size(); ++i) {
        const RoadPoint p = nearest_on(static_cast<int>(i), x, y);
        if (p.distance_m <= roads[i].width_m / 2 + margin_m) return true;
    }
    return false;
}

}  // namespace solar::host_sim
