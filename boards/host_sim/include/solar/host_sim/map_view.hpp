// A top-down picture of a simulation: ground, roads, obstacles, person and the driven path.
#pragma once

#include <opencv2/core.hpp>
#include <span>
#include <string>

#include "solar/host_sim/simulation.hpp"

namespace solar::host_sim {

// BGR image at about 5 cm per pixel, north up, path drawn in red.
[[nodiscard]] cv::Mat top_down_map(const Simulation& sim, double m_per_px = 0.05);

// The same ground with a path given point by point, each with its own colour (BGR), and a
// caption; e.g. the path coloured by who was driving.
[[nodiscard]] cv::Mat top_down_map(const Simulation& sim, std::span<const Pose2> path,
                                   std::span<const cv::Scalar> colours, const std::string& caption,
                                   double m_per_px = 0.05);

}  // namespace solar::host_sim
