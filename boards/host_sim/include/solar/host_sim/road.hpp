// Road network of the simulated world: smooth centre lines built from straights and arcs.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace solar::host_sim {

struct Pose2 {
    double x_m = 0;
    double y_m = 0;
    double heading_rad = 0;  // 0 = +x, counter-clockwise positive
};

struct RoadSample {
    double s_m;  // arc length from the road's start
    double x_m;
    double y_m;
    double heading_rad;
    double curvature_1pm;  // signed, left positive
};

// One road: a centre line sampled every few centimetres, a width, and where it leads.
struct Road {
    std::string id;
    double width_m = 1.0;
    std::vector<RoadSample> samples;
    // Successors by the label a route plan uses ("left", "right", "straight").
    std::vector<std::pair<std::string, int>> next;

    [[nodiscard]] double length_m() const { return samples.empty() ? 0 : samples.back().s_m; }
    [[nodiscard]] Pose2 pose_at(double s_m) const;
    [[nodiscard]] bool is_fork() const { return next.size() > 1; }
};

// Where a point lies relative to a road.
struct RoadPoint {
    int road = -1;
    std::size_t index = 0;    // nearest sample
    double s_m = 0;           // along the road
    double offset_m = 0;      // signed lateral distance, left of the centre line positive
    double distance_m = 1e9;  // |offset|, or distance to the road's end beyond it
    double heading_rad = 0;   // road heading there
};

// A piece of centre line: a straight of length_m, or an arc of radius_m turning angle_rad
// (positive left).
struct Segment {
    enum class Kind { kStraight, kArc } kind = Kind::kStraight;
    double length_m = 0;
    double radius_m = 0;
    double angle_rad = 0;
};

// Samples a centre line from a start pose and segments, every step_m.
[[nodiscard]] std::vector<RoadSample> sample_segments(Pose2 start, const std::vector<Segment>& segs,
                                                      double step_m = 0.05);

class RoadNetwork {
public:
    std::vector<Road> roads;

    [[nodiscard]] int find(const std::string& id) const;
    // How many roads lead into `road` (2 or more: a merge at its start).
    [[nodiscard]] int predecessors(int road) const;
    // Nearest point over all roads.
    [[nodiscard]] RoadPoint nearest(double x_m, double y_m) const;
    // Nearest point on one road, searched within +-window samples of hint (all if hint < 0).
    [[nodiscard]] RoadPoint nearest_on(int road, double x_m, double y_m, long hint = -1,
                                       long window = 200) const;
    // True if (x, y) is within half a road width (plus margin) of some road's centre line.
    [[nodiscard]] bool on_road(double x_m, double y_m, double margin_m = 0) const;
};

[[nodiscard]] double wrap_angle(double a_rad);

}  // namespace solar::host_sim
