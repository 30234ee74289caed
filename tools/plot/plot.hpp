// Line and bar plots drawn with OpenCV into a PNG-ready image: axes, ticks, labels, legend.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace solar::plot {

struct Series {
    std::string label;
    std::vector<double> x;
    std::vector<double> y;
    bool bars = false;     // draw as bars from y = 0 instead of a line
    double bar_width = 0;  // in x units; 0 = fitted to the spacing of the points
    bool points = false;   // draw as dots (a scatter) instead of a line
};

struct Panel {
    std::string title;
    std::string x_label;
    std::string y_label;
    std::vector<Series> series;
    // Optional fixed ranges; where lo >= hi the range is fitted to the data.
    double y_lo = 0;
    double y_hi = 0;
    double x_lo = 0;
    double x_hi = 0;
};

// Renders panels row by row, `columns` per row, each panel_w x panel_h pixels, on white.
// Series colours cycle through a fixed palette; each panel's legend sits right of its plot.
[[nodiscard]] cv::Mat render(const std::vector<Panel>& panels, int panel_w = 1000,
                             int panel_h = 420, int columns = 1);

// A matrix (CV_64F, rows x columns) as a heat map (viridis, 0 .. its maximum) with a title,
// stretched or shrunk to about width x height pixels.
[[nodiscard]] cv::Mat heat_map(const cv::Mat& values, const std::string& title, int width,
                               int height);

// Writes the image as PNG; returns false (and says why on stderr) if it cannot.
bool write_png(const std::string& path, const cv::Mat& image);

}  // namespace solar::plot
