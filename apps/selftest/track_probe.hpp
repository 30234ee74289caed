// Times the distribution-field tracker where there is no scene to film: a textured square
// circling over a textured background, as YUYV frames (what the car's camera delivers), at a
// compile-time size. Used by the self-test's `tracker` check and by solar-bench-core.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <solar/track/df_tracker.hpp>

namespace solar::selftest {

template <int Width, int Height>
class TrackScene {
public:
    static constexpr int kTarget = Width / 6;  // the square's side, pixels
    static constexpr int kPeriod = 60;         // frames a circle

    // Frame n: draws it and says where the square is.
    track::Box draw(int n) noexcept {
        const double a = 2 * std::numbers::pi * n / kPeriod;
        const double cx = Width / 2.0 + Width / 5.0 * std::cos(a);
        const double cy = Height / 2.0 + Height / 5.0 * std::sin(a);
        const int x0 = static_cast<int>(std::lround(cx - kTarget / 2.0));
        const int y0 = static_cast<int>(std::lround(cy - kTarget / 2.0));
        for (int y = 0; y < Height; ++y)
            for (int x = 0; x < Width; ++x) {
                const bool in = x >= x0 && x < x0 + kTarget && y >= y0 && y < y0 + kTarget;
                // The square's texture moves with it; the background's stays.
                const int v = in ? 60 + texture(x - x0, y - y0, 7) : 40 + texture(x, y, 3) / 2;
                yuyv_[static_cast<std::size_t>(y * 2 * Width + 2 * x)] =
                    static_cast<std::uint8_t>(std::clamp(v, 0, 255));
                yuyv_[static_cast<std::size_t>(y * 2 * Width + 2 * x + 1)] = 128;  // grey chroma
            }
        return {static_cast<float>(x0), static_cast<float>(y0), kTarget, kTarget};
    }
    [[nodiscard]] features::ImageView view() const noexcept {
        return {yuyv_.data(), Width, Height, 2 * Width, 2};
    }

private:
    // Blocks of `cell` pixels with pseudo-random grey levels 0 .. 150.
    static int texture(int x, int y, int cell) noexcept {
        auto h = static_cast<std::uint32_t>(x / cell) * 73856093u ^
                 static_cast<std::uint32_t>(y / cell) * 19349663u ^
                 static_cast<std::uint32_t>(cell);
        h ^= h >> 13;
        h *= 0x5bd1e995u;
        h ^= h >> 15;
        return static_cast<int>(h % 151u);
    }
    std::array<std::uint8_t, static_cast<std::size_t>(Width* Height * 2)> yuyv_{};
};

struct TrackTiming {
    int frames = 0;
    double mean_us = 0, max_us = 0;  // tracker time per frame (the clock of this machine)
    float final_iou = 0;             // where it ended against where the square was
    float min_iou = 1;
};

// Tracks `frames` frames of the scene (drawing excluded from the times).
template <class Tracker, int Width, int Height>
TrackTiming time_tracker(Tracker& t, TrackScene<Width, Height>& scene, int frames) noexcept {
    TrackTiming r;
    (void)t.init(scene.view(), scene.draw(0));
    double total_us = 0;
    for (int n = 1; n <= frames; ++n) {
        const track::Box truth = scene.draw(n);
        const auto t0 = std::chrono::steady_clock::now();
        const track::TrackResult res = t.track(scene.view());
        const double us =
            std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0)
                .count();
        total_us += us;
        r.max_us = std::max(r.max_us, us);
        r.final_iou = track::iou(res.box, truth);
        r.min_iou = std::min(r.min_iou, r.final_iou);
        ++r.frames;
    }
    r.mean_us = r.frames ? total_us / r.frames : 0;
    return r;
}

}  // namespace solar::selftest
