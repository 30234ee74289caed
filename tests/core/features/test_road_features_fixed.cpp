// Road features in fixed point (q16_16) against the same template in float: the same image
// gives the same grid, chromaticity, texture, contrast, thumbnail and channel code within the
// bounds stated here, at camera sizes up to VGA (sums of a cell's pixels are kept in q31_32).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "solar/features/road_features.hpp"

namespace {

using solar::features::ImageView;
using Fixed = solar::num::q16_16;
template <class S>
using AllPlanes = solar::features::RoadFeatures<32, 16, 7, true, true, true, true, S>;

// A colour road scene: a grey road narrowing to the horizon between green verges, a light
// gradient, a shadow band and sensor noise.
std::vector<std::uint8_t> road_scene(int w, int h, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0, 6);
    std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w * h * 3));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double depth = static_cast<double>(y) / h;  // 0 at the top
            const double half = 0.1 + 0.35 * depth, centre = 0.5 + 0.1 * std::sin(3 * depth);
            const bool road = std::abs(static_cast<double>(x) / w - centre) < half;
            const double light =
                (0.7 + 0.5 * static_cast<double>(x) / w) * (y > h / 2 && y < 2 * h / 3 ? 0.5 : 1.0);
            const double r = road ? 120 : 70, g = road ? 118 : 140, b = road ? 115 : 60;
            std::uint8_t* p = &rgb[static_cast<std::size_t>((y * w + x) * 3)];
            const double c[3] = {r, g, b};
            for (int k = 0; k < 3; ++k)
                p[k] = static_cast<std::uint8_t>(std::clamp(c[k] * light + noise(rng), 0.0, 255.0));
        }
    return rgb;
}

// The same picture as YUYV (BT.601 limited range, U and V shared by a pair of pixels).
std::vector<std::uint8_t> to_yuyv(const std::vector<std::uint8_t>& rgb, int w, int h) {
    std::vector<std::uint8_t> out(static_cast<std::size_t>(w * h * 2));
    const auto clamp8 = [](double v) {
        return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    };
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; x += 2) {
            const std::uint8_t* a = &rgb[static_cast<std::size_t>((y * w + x) * 3)];
            const std::uint8_t* b = a + 3;
            const auto luma = [](const std::uint8_t* p) {
                return 16 + 0.257 * p[0] + 0.504 * p[1] + 0.098 * p[2];
            };
            const double r = (a[0] + b[0]) / 2.0, g = (a[1] + b[1]) / 2.0, bl = (a[2] + b[2]) / 2.0;
            std::uint8_t* q = &out[static_cast<std::size_t>((y * w + x) * 2)];
            q[0] = clamp8(luma(a));
            q[1] = clamp8(128 - 0.148 * r - 0.291 * g + 0.439 * bl);
            q[2] = clamp8(luma(b));
            q[3] = clamp8(128 + 0.439 * r - 0.368 * g - 0.071 * bl);
        }
    return out;
}

template <class Cells>
double max_diff(const std::array<float, 512>& f, const Cells& q) {
    double m = 0;
    for (std::size_t i = 0; i < f.size(); ++i)
        m = std::max(m, std::abs(static_cast<double>(f[i]) - static_cast<double>(q[i])));
    return m;
}

template <class In>
std::vector<double> dense(const In& in) {
    std::vector<double> v(static_cast<std::size_t>(In::kInputs), 0.0);
    for (int e = 0; e < in.count; ++e)
        v[static_cast<std::size_t>(in.index[static_cast<std::size_t>(e)])] =
            static_cast<double>(in.value[static_cast<std::size_t>(e)]);
    return v;
}

struct Diffs {
    double grid = 0, chroma = 0, texture = 0, contrast = 0, thumb = 0, code = 0;
};

Diffs compare(const ImageView& img, int top) {
    static AllPlanes<float> f;
    static AllPlanes<Fixed> q;
    EXPECT_TRUE(f.compute(img, top));
    EXPECT_TRUE(q.compute(img, top));
    Diffs d;
    d.grid = max_diff(f.grid, q.grid);
    d.chroma = std::max(max_diff(f.excess_green, q.excess_green), max_diff(f.red_blue, q.red_blue));
    d.texture = max_diff(f.texture, q.texture);
    d.contrast = max_diff(f.contrast, q.contrast);
    for (int i = 0; i < AllPlanes<float>::kRegressors; ++i)
        d.thumb = std::max(
            d.thumb, std::abs(static_cast<double>(f.thumb(i)) - static_cast<double>(q.thumb(i))));
    const auto a = dense(f.input), b = dense(q.input);
    for (std::size_t i = 0; i < a.size(); ++i) d.code = std::max(d.code, std::abs(a[i] - b[i]));
    return d;
}

// The bounds, three times what this suite measured (q16_16's ulp is 1.5e-5): grey levels
// within 0.003 for the grid (measured 0.001) and 0.002 for the contrast (6.6e-4), chromaticity
// and texture within 3e-5 (8.6e-6, 8.4e-6), the thumbnail (0..1) within 5e-5 (1.6e-5), every
// channel weight (0..1) within 3e-4 (9.2e-5 before the far-tail floor, 1.0e-4 with it: the
// taper's slope of 2 doubles a difference between the floor and twice it; 2026-12-25).
void expect_within_bounds(const Diffs& d) {
    EXPECT_LE(d.grid, 0.003);
    EXPECT_LE(d.contrast, 0.002);
    EXPECT_LE(d.chroma, 3e-5);
    EXPECT_LE(d.texture, 3e-5);
    EXPECT_LE(d.thumb, 5e-5);
    EXPECT_LE(d.code, 3e-4);
}

TEST(FixedFeatures, AnRgbRoadGivesTheFloatFeaturesWithinTheBounds) {
    for (const auto& [w, h] : {std::pair{160, 120}, std::pair{320, 240}, std::pair{640, 480}}) {
        const auto rgb = road_scene(w, h, 7);
        const Diffs d = compare({rgb.data(), w, h, w * 3, 3}, h / 3);
        SCOPED_TRACE(w);
        expect_within_bounds(d);
    }
}

TEST(FixedFeatures, YuyvAndLumaFramesGiveTheFloatFeaturesWithinTheBounds) {
    const int w = 320, h = 240;
    const auto rgb = road_scene(w, h, 11);
    const auto yuyv = to_yuyv(rgb, w, h);
    expect_within_bounds(compare({yuyv.data(), w, h, w * 2, 2}, 70));
    std::vector<std::uint8_t> grey(static_cast<std::size_t>(w * h));
    for (std::size_t i = 0; i < grey.size(); ++i) grey[i] = yuyv[2 * i];
    expect_within_bounds(compare({grey.data(), w, h, w, 1}, 70));
}

TEST(FixedFeatures, AWhiteVgaFrameReadsWhiteNotASaturatedSum) {
    // A cell of a VGA frame below row 160 is 20 x 20 pixels: 102,000 grey levels, more than
    // q16_16 holds (32,768); the cell means come out as 255 all the same.
    const int w = 640, h = 480;
    std::vector<std::uint8_t> white(static_cast<std::size_t>(w * h), 255);
    solar::features::Grid<32, 16, Fixed> g{};
    ASSERT_TRUE((solar::features::area_downsample<32, 16>({white.data(), w, h, w, 1}, 160, g)));
    for (const Fixed v : g) EXPECT_NEAR(static_cast<double>(v), 255.0, 1e-4);
}

TEST(FixedFeatures, BadImagesAreRefusedAsInFloat) {
    AllPlanes<Fixed> q;
    std::vector<std::uint8_t> img(100, 0);
    EXPECT_FALSE(q.compute({nullptr, 10, 10, 10, 1}, 0));
    EXPECT_FALSE(q.input.valid);
    EXPECT_FALSE(q.compute({img.data(), 10, 10, 10, 1}, 0));  // fewer pixels than cells
}

}  // namespace
