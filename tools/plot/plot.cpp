// Line and bar plots drawn with OpenCV: the plotting every solar tool shares.
#include "plot.hpp"

#include <fmt/format.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace solar::plot {
namespace {

const std::vector<cv::Scalar> kPalette = {
    {180, 119, 31}, {14, 127, 255},  {44, 160, 44},   {40, 39, 214},  {189, 103, 148},
    {75, 86, 140},  {194, 119, 227}, {127, 127, 127}, {34, 189, 188}, {207, 190, 23},
};
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

// Tick step of 1, 2 or 5 times a power of ten giving about `target` ticks.
double nice_step(double span, int target) {
    const double raw = span / target;
    const double mag = std::pow(10.0, std::floor(std::log10(raw)));
    for (const double m : {1.0, 2.0, 5.0, 10.0})
        if (raw <= m * mag) return m * mag;
    return 10.0 * mag;
}

std::string tick_label(double v, double step) {
    if (std::abs(v) < step * 1e-6) return "0";
    const double a = std::abs(v);
    if (a >= 1e4 || a < 1e-3) return fmt::format("{:.1e}", v);
    const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step))));
    return fmt::format("{:.{}f}", v, decimals);
}

void put(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.45,
         cv::Scalar colour = {0, 0, 0}) {
    cv::putText(img, s, at, kFont, scale, colour, 1, cv::LINE_AA);
}

cv::Size text_size(const std::string& s, double scale = 0.45) {
    int base = 0;
    return cv::getTextSize(s, kFont, scale, 1, &base);
}

void draw_panel(cv::Mat& img, const Panel& p) {
    // The legend gets its own strip right of the plot so it never hides data.
    int legend_w = 0;
    for (const Series& s : p.series) legend_w = std::max(legend_w, text_size(s.label).width);
    const int legend_strip = p.series.empty() ? 0 : legend_w + 56;
    const int left = 90, right = 20 + legend_strip, top = 36, bottom = 56;
    const cv::Rect area(left, top, img.cols - left - right, img.rows - top - bottom);

    double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo;
    double y_lo = x_lo, y_hi = -x_lo;
    for (const Series& s : p.series) {
        for (const double v : s.x)
            if (std::isfinite(v)) x_lo = std::min(x_lo, v), x_hi = std::max(x_hi, v);
        for (const double v : s.y)
            if (std::isfinite(v)) y_lo = std::min(y_lo, v), y_hi = std::max(y_hi, v);
        if (s.bars) y_lo = std::min(y_lo, 0.0), y_hi = std::max(y_hi, 0.0);
    }
    if (p.y_lo < p.y_hi) y_lo = p.y_lo, y_hi = p.y_hi;
    if (p.x_lo < p.x_hi) x_lo = p.x_lo, x_hi = p.x_hi;
    if (!std::isfinite(x_lo)) x_lo = 0, x_hi = 1;
    if (!std::isfinite(y_lo)) y_lo = 0, y_hi = 1;
    if (x_hi - x_lo <= 0) x_lo -= 0.5, x_hi += 0.5;
    if (y_hi - y_lo <= 1e-300) {
        const double pad = std::max(1e-12, std::abs(y_hi) * 0.1);
        y_lo -= pad, y_hi += pad;
    }
    const double y_pad = (y_hi - y_lo) * 0.05;
    if (!(p.y_lo < p.y_hi)) y_lo -= y_pad, y_hi += y_pad;

    auto px = [&](double x) {
        const double c = std::clamp(x, x_lo, x_hi);
        return area.x + static_cast<int>(std::lround((c - x_lo) / (x_hi - x_lo) * area.width));
    };
    auto py = [&](double y) {
        const double c = std::clamp(y, y_lo, y_hi);
        return area.y + area.height -
               static_cast<int>(std::lround((c - y_lo) / (y_hi - y_lo) * area.height));
    };

    // Grid and ticks.
    const double xs = nice_step(x_hi - x_lo, 8), ys = nice_step(y_hi - y_lo, 6);
    for (double x = std::ceil(x_lo / xs) * xs; x <= x_hi + xs * 1e-9; x += xs) {
        cv::line(img, {px(x), area.y}, {px(x), area.y + area.height}, {230, 230, 230}, 1);
        const std::string s = tick_label(x, xs);
        put(img, s, {px(x) - text_size(s).width / 2, area.y + area.height + 18});
    }
    for (double y = std::ceil(y_lo / ys) * ys; y <= y_hi + ys * 1e-9; y += ys) {
        cv::line(img, {area.x, py(y)}, {area.x + area.width, py(y)}, {230, 230, 230}, 1);
        const std::string s = tick_label(y, ys);
        put(img, s, {area.x - 8 - text_size(s).width, py(y) + 5});
    }
    if (y_lo < 0 && y_hi > 0)
        cv::line(img, {area.x, py(0)}, {area.x + area.width, py(0)}, {160, 160, 160}, 1);
    cv::rectangle(img, area, {0, 0, 0}, 1);

    // Data.
    for (std::size_t si = 0; si < p.series.size(); ++si) {
        const Series& s = p.series[si];
        const cv::Scalar colour = kPalette[si % kPalette.size()];
        const std::size_t n = std::min(s.x.size(), s.y.size());
        if (s.bars) {
            const double w = s.bar_width > 0 ? s.bar_width / 2
                             : n > 1         ? (x_hi - x_lo) / static_cast<double>(n) * 0.35
                                             : (x_hi - x_lo) * 0.01;
            for (std::size_t i = 0; i < n; ++i)
                cv::rectangle(img, cv::Point(px(s.x[i] - w), py(s.y[i])),
                              cv::Point(px(s.x[i] + w), py(0)), colour, cv::FILLED);
            continue;
        }
        if (s.points) {
            for (std::size_t i = 0; i < n; ++i)
                if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]))
                    cv::circle(img, {px(s.x[i]), py(s.y[i])}, 2, colour, cv::FILLED, cv::LINE_AA);
            continue;
        }
        std::vector<cv::Point> run;
        auto flush = [&] {
            if (run.size() > 1)
                cv::polylines(img, run, false, colour, 2, cv::LINE_AA);
            else if (run.size() == 1)
                cv::circle(img, run[0], 3, colour, cv::FILLED, cv::LINE_AA);
            run.clear();
        };
        for (std::size_t i = 0; i < n; ++i) {
            if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) {
                run.emplace_back(px(s.x[i]), py(s.y[i]));
            } else {
                flush();
            }
        }
        flush();
    }

    // Labels.
    put(img, p.title, {area.x, 24}, 0.6);
    put(img, p.x_label, {area.x + area.width / 2 - text_size(p.x_label).width / 2, img.rows - 14});
    cv::Mat label(24, std::max(1, text_size(p.y_label).width + 8), CV_8UC3, cv::Scalar::all(255));
    put(label, p.y_label, {4, 17});
    cv::Mat rotated;
    cv::rotate(label, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int ry = std::max(0, area.y + area.height / 2 - rotated.rows / 2);
    const int rh = std::min(rotated.rows, img.rows - ry);
    rotated(cv::Rect(0, 0, rotated.cols, rh)).copyTo(img(cv::Rect(6, ry, rotated.cols, rh)));

    // Legend, in its strip right of the plot area.
    if (!p.series.empty()) {
        const int lx = area.x + area.width + 12, ly = area.y;
        const int lh = static_cast<int>(p.series.size()) * 18 + 8;
        cv::rectangle(img, cv::Rect(lx, ly, legend_w + 40, lh), {120, 120, 120}, 1);
        for (std::size_t si = 0; si < p.series.size(); ++si) {
            const int y = ly + 16 + static_cast<int>(si) * 18;
            const cv::Scalar colour = kPalette[si % kPalette.size()];
            cv::line(img, {lx + 6, y - 4}, {lx + 28, y - 4}, colour, 3, cv::LINE_AA);
            put(img, p.series[si].label, {lx + 34, y});
        }
    }
}

}  // namespace

cv::Mat render(const std::vector<Panel>& panels, int panel_w, int panel_h, int columns) {
    const int cols = std::max(1, columns);
    const int n = static_cast<int>(std::max<std::size_t>(1, panels.size()));
    const int rows = (n + cols - 1) / cols;
    cv::Mat img(panel_h * rows, panel_w * std::min(cols, n), CV_8UC3, cv::Scalar::all(255));
    for (std::size_t i = 0; i < panels.size(); ++i) {
        const int r = static_cast<int>(i) / cols, c = static_cast<int>(i) % cols;
        cv::Mat sub = img(cv::Rect(c * panel_w, r * panel_h, panel_w, panel_h));
        draw_panel(sub, panels[i]);
    }
    return img;
}

bool write_png(const std::string& path, const cv::Mat& image) {
    try {
        if (cv::imwrite(path, image)) return true;
    } catch (const cv::Exception& e) {
        std::fprintf(stderr, "cannot write %s: %s\n", path.c_str(), e.what());
        return false;
    }
    std::fprintf(stderr, "cannot write %s\n", path.c_str());
    return false;
}

cv::Mat heat_map(const cv::Mat& values, const std::string& title, int width, int height) {
    double vmax = 0;
    cv::minMaxLoc(values, nullptr, &vmax);
    cv::Mat grey, heat, big;
    values.convertTo(grey, CV_8U, vmax > 0 ? 255.0 / vmax : 0.0);
    cv::applyColorMap(grey, heat, cv::COLORMAP_VIRIDIS);
    cv::resize(heat, big, {width, height}, 0, 0,
               values.cols > width ? cv::INTER_AREA : cv::INTER_NEAREST);
    cv::Mat canvas(height + 60, width + 20, CV_8UC3, cv::Scalar::all(255));
    big.copyTo(canvas(cv::Rect(10, 40, width, height)));
    cv::putText(canvas, fmt::format("{}, max {:.3g}", title, vmax), {10, 26},
                cv::FONT_HERSHEY_SIMPLEX, 0.55, {0, 0, 0}, 1, cv::LINE_AA);
    return canvas;
}

}  // namespace solar::plot
