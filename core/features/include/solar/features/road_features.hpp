// Image features for road following (ALGORITHMS.md 5): the region below the horizon,
// area-downsampled to a fixed grid, each cell channel coded; plus a coarse thumbnail for the
// local regressions. Plain loops over a borrowed image: no OpenCV, no heap.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>

#include "solar/channels/channels.hpp"
#include "solar/learn/sparse_input.hpp"

namespace solar::features {

// An 8-bit image the caller owns: 1 channel (luma) or 3 (RGB, converted to luma here).
struct ImageView {
    const std::uint8_t* data = nullptr;
    int width = 0;
    int height = 0;
    int stride_bytes = 0;
    int channels = 1;
    [[nodiscard]] bool valid() const noexcept {
        return data && width > 0 && height > 0 && (channels == 1 || channels == 3) &&
               stride_bytes >= width * channels;
    }
};

// Source pixels [first, last] cover destination cell i; the end pixels only partly (weights).
struct Span {
    int first = 0, last = -1;
    float w_first = 0, w_last = 0;  // coverage of the first and last pixel, in pixels (<= 1)
};

// How `n_src` pixels fall into `n_dst` equal cells (area averaging, as OpenCV's INTER_AREA).
template <int NDst>
void area_spans(int n_src, std::array<Span, static_cast<std::size_t>(NDst)>& out) noexcept {
    const double scale = static_cast<double>(n_src) / NDst;
    for (int i = 0; i < NDst; ++i) {
        const double a = i * scale, b = (i + 1) * scale;
        Span& s = out[static_cast<std::size_t>(i)];
        s.first = static_cast<int>(a);
        s.last = std::min(n_src - 1, static_cast<int>(b - 1e-9));
        if (s.first == s.last) {
            s.w_first = s.w_last = static_cast<float>(b - a);
        } else {
            s.w_first = static_cast<float>(s.first + 1 - a);
            s.w_last = static_cast<float>(b - s.last);
        }
    }
}

template <int W, int H>
using Grid = std::array<float, static_cast<std::size_t>(W) * H>;

// Mean intensity (0..255) of each of W x H cells of the rows [top_row, height) of `img`.
// Returns false (and leaves `out` alone) for an unusable image or ROI.
template <int W, int H>
bool area_downsample(const ImageView& img, int top_row, Grid<W, H>& out) noexcept {
    if (!img.valid() || top_row < 0 || img.height - top_row < H || img.width < W) return false;
    std::array<Span, static_cast<std::size_t>(W)> xs{};
    std::array<Span, static_cast<std::size_t>(H)> ys{};
    area_spans<W>(img.width, xs);
    area_spans<H>(img.height - top_row, ys);
    const float cell_area =
        static_cast<float>(img.width) / W * (static_cast<float>(img.height - top_row) / H);
    auto luma = [&](const std::uint8_t* p) noexcept -> float {
        if (img.channels == 1) return p[0];
        return 0.299f * p[0] + 0.587f * p[1] + 0.114f * p[2];  // BT.601, as OpenCV's RGB2GRAY
    };
    for (int cy = 0; cy < H; ++cy) {
        const Span& sy = ys[static_cast<std::size_t>(cy)];
        std::array<float, static_cast<std::size_t>(W)> acc{};
        for (int y = sy.first; y <= sy.last; ++y) {
            const float wy = y == sy.first ? sy.w_first : (y == sy.last ? sy.w_last : 1.f);
            const std::uint8_t* row =
                img.data + static_cast<std::ptrdiff_t>(top_row + y) * img.stride_bytes;
            for (int cx = 0; cx < W; ++cx) {
                const Span& sx = xs[static_cast<std::size_t>(cx)];
                float sum = 0;
                for (int x = sx.first; x <= sx.last; ++x) {
                    const float wx = x == sx.first ? sx.w_first : (x == sx.last ? sx.w_last : 1.f);
                    sum += wx * luma(row + x * img.channels);
                }
                acc[static_cast<std::size_t>(cx)] += wy * sum;
            }
        }
        for (int cx = 0; cx < W; ++cx)
            out[static_cast<std::size_t>(cy * W + cx)] =
                acc[static_cast<std::size_t>(cx)] / cell_area;
    }
    return true;
}

// The learner's view of one frame: every cell of a W x H grid coded in Pix channels over
// 0..255 (sparse, 3 active per cell), and a (W/2) x (H/2) thumbnail in 0..1 plus a bias term.
// With NormaliseGain the grid is scaled to a mean of kGainMean first, so a brighter or darker
// scene (sun, cloud, exposure) gives the same features.
template <int W, int H, int Pix, bool NormaliseGain = false>
struct RoadFeatures {
    static constexpr float kGainMean = 110.f;
    static_assert(W % 2 == 0 && H % 2 == 0, "the thumbnail halves the grid");
    static constexpr int kCells = W * H;
    static constexpr int kInputs = kCells * Pix;
    static constexpr int kThumbW = W / 2, kThumbH = H / 2;
    static constexpr int kRegressors = kThumbW * kThumbH + 1;
    using Input = learn::SparseInput<float, kInputs, 3 * kCells>;
    using Thumb = Eigen::Matrix<float, kRegressors, 1>;

    Grid<W, H> grid{};
    Input input;
    Thumb thumb = Thumb::Zero();

    // Fills all three from `img`, cells taken from the rows below `top_row`.
    bool compute(const ImageView& img, int top_row) noexcept {
        static constexpr channels::Encoder<channels::Cos2Basis, channels::LinearLayout<float, Pix>>
            kPixel{{0.f, 255.f}};
        input.clear();
        if (!area_downsample<W, H>(img, top_row, grid)) {
            input.valid = false;
            return false;
        }
        if constexpr (NormaliseGain) {
            float sum = 0;
            for (const float v : grid) sum += v;
            const float gain = kGainMean / std::max(1.f, sum / static_cast<float>(kCells));
            for (float& v : grid) v = std::min(255.f, v * gain);
        }
        for (int i = 0; i < kCells; ++i)
            input.add(kPixel.encode(grid[static_cast<std::size_t>(i)]), i * Pix);
        // Averaging 2 x 2 equal cells is the area downsampling of the same rows to half size.
        for (int ty = 0; ty < kThumbH; ++ty)
            for (int tx = 0; tx < kThumbW; ++tx) {
                const auto at = [&](int x, int y) {
                    return grid[static_cast<std::size_t>(y * W + x)];
                };
                const float m = at(2 * tx, 2 * ty) + at(2 * tx + 1, 2 * ty) +
                                at(2 * tx, 2 * ty + 1) + at(2 * tx + 1, 2 * ty + 1);
                thumb(ty * kThumbW + tx) = m / (4.f * 255.f);
            }
        thumb(kRegressors - 1) = 1.f;
        return input.valid;
    }
};

}  // namespace solar::features
