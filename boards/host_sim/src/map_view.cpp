// Top-down map of a simulation, for people: the baked ground, obstacles and the path driven.
#include "solar/host_sim/map_view.hpp"

#include <opencv2/imgproc.hpp>

namespace solar::host_sim {

namespace {

cv::Mat ground_view(const Simulation& sim, double m_per_px) {
    const Ground& g = sim.ground();
    const double scale = g.res_m() / m_per_px;
    cv::Mat map;
    cv::resize(g.bgr(), map, {}, scale, scale, cv::INTER_AREA);
    for (const Upright& u : sim.uprights()) {
        const cv::Point2d p = g.to_pixel(u.x_m, u.y_m);
        cv::circle(map, cv::Point(static_cast<int>(p.x * scale), static_cast<int>(p.y * scale)),
                   std::max(2, static_cast<int>(u.radius_m / m_per_px)),
                   cv::Scalar(u.bgr[0], u.bgr[1], u.bgr[2]), cv::FILLED, cv::LINE_AA);
    }
    return map;
}

}  // namespace

cv::Mat top_down_map(const Simulation& sim, std::span<const Pose2> path,
                     std::span<const cv::Scalar> colours, const std::string& caption,
                     double m_per_px) {
    cv::Mat map = ground_view(sim, m_per_px);
    const Ground& g = sim.ground();
    const double scale = g.res_m() / m_per_px;
    auto px = [&](const Pose2& q) {
        const cv::Point2d p = g.to_pixel(q.x_m, q.y_m);
        return cv::Point(static_cast<int>(p.x * scale), static_cast<int>(p.y * scale));
    };
    for (std::size_t i = 1; i < path.size() && i < colours.size(); ++i)
        cv::line(map, px(path[i - 1]), px(path[i]), colours[i], 2, cv::LINE_AA);
    cv::putText(map, caption, {10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {255, 255, 255}, 2,
                cv::LINE_AA);
    return map;
}

cv::Mat top_down_map(const Simulation& sim, double m_per_px) {
    const Ground& g = sim.ground();
    const double scale = g.res_m() / m_per_px;
    cv::Mat map = ground_view(sim, m_per_px);
    auto px = [&](double x, double y) {
        const cv::Point2d p = g.to_pixel(x, y);
        return cv::Point(static_cast<int>(p.x * scale), static_cast<int>(p.y * scale));
    };
    std::vector<cv::Point> path;
    for (const Pose2& p : sim.path()) path.push_back(px(p.x_m, p.y_m));
    if (path.size() > 1) cv::polylines(map, path, false, {40, 40, 230}, 2, cv::LINE_AA);
    const Pose2 car = sim.vehicle().state().pose;
    cv::circle(map, px(car.x_m, car.y_m), 5, {0, 0, 0}, 2, cv::LINE_AA);
    cv::putText(map,
                sim.scenario().name + " (path in red, 1 px = " +
                    std::to_string(static_cast<int>(m_per_px * 100)) + " cm)",
                {10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {255, 255, 255}, 2, cv::LINE_AA);
    return map;
}

}  // namespace solar::host_sim
