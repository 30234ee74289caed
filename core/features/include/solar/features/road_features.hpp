// Image features for road following (ALGORITHMS.md 5): the region below the horizon,
// area-downsampled to a fixed grid, each cell channel coded; plus a coarse thumbnail for the
// local regressions. Plain loops over a borrowed image: no OpenCV, no heap. One template for
// every scalar S (float, or fixed point: sums of many pixels are then kept in num::Wide<S>).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>
#include <utility>

#include "solar/channels/channels.hpp"
#include "solar/learn/sparse_input.hpp"
#include "solar/numeric/fixed_eigen.hpp"
#include "solar/numeric/math.hpp"

namespace solar::features {

// An 8-bit image the caller owns: `channels` 1 (luma), 3 (RGB) or 2 (YUYV, as V4L2 cameras
// deliver it: 4:2:2, Y0 U Y1 V per pair of pixels, BT.601 limited range; the width is even).
struct ImageView {
    const std::uint8_t* data = nullptr;
    int width = 0;
    int height = 0;
    int stride_bytes = 0;
    int channels = 1;
    [[nodiscard]] bool valid() const noexcept {
        return data && width > 0 && height > 0 &&
               (channels == 1 || channels == 3 || (channels == 2 && width % 2 == 0)) &&
               stride_bytes >= width * channels;
    }
};

// A literal in scalar S, converted when the program is compiled (for float the literal itself).
template <num::Real S>
[[nodiscard]] consteval S lit(float v) noexcept {
    return static_cast<S>(v);
}

// BT.601 limited-range YUV to RGB in 0..255 (the conversion OpenCV's COLOR_YUV2RGB_YUYV does).
template <num::Real S = float>
struct Rgb {
    S r{0}, g{0}, b{0};
};
template <num::Real S = float>
[[nodiscard]] inline Rgb<S> rgb_from_yuv(std::type_identity_t<S> y, std::type_identity_t<S> u,
                                         std::type_identity_t<S> v) noexcept {
    const S l = lit<S>(1.164f) * (y - lit<S>(16.f)), cu = u - lit<S>(128.f), cv = v - lit<S>(128.f);
    const S lo = lit<S>(0.f), hi = lit<S>(255.f);
    return {std::clamp(l + lit<S>(1.596f) * cv, lo, hi),
            std::clamp(l - lit<S>(0.813f) * cv - lit<S>(0.391f) * cu, lo, hi),
            std::clamp(l + lit<S>(2.018f) * cu, lo, hi)};
}
// Pixel x of a YUYV row as RGB: its own Y with the U and V its pair shares.
template <num::Real S = float>
[[nodiscard]] inline Rgb<S> yuyv_pixel(const std::uint8_t* row, int x) noexcept {
    const std::uint8_t* pair = row + 4 * (x / 2);
    return rgb_from_yuv<S>(S(row[2 * x]), S(pair[1]), S(pair[3]));
}

// Source pixels [first, last] cover destination cell i; the end pixels only partly (weights).
template <num::Real S = float>
struct Span {
    int first = 0, last = -1;
    S w_first{0}, w_last{0};  // coverage of the first and last pixel, in pixels (<= 1)
    // Of pixel i in [first, last]: its share of the cell.
    [[nodiscard]] S coverage(int i) const noexcept {
        return i == first ? w_first : (i == last ? w_last : S{1});
    }
};

// How `n_src` pixels fall into `n_dst` equal cells (area averaging, as OpenCV's INTER_AREA).
template <int NDst, num::Real S = float>
void area_spans(int n_src, std::array<Span<S>, static_cast<std::size_t>(NDst)>& out) noexcept {
    const double scale = static_cast<double>(n_src) / NDst;
    for (int i = 0; i < NDst; ++i) {
        const double a = i * scale, b = (i + 1) * scale;
        Span<S>& s = out[static_cast<std::size_t>(i)];
        s.first = static_cast<int>(a);
        s.last = std::min(n_src - 1, static_cast<int>(b - 1e-9));
        if (s.first == s.last) {
            s.w_first = s.w_last = static_cast<S>(b - a);
        } else {
            s.w_first = static_cast<S>(s.first + 1 - a);
            s.w_last = static_cast<S>(b - s.last);
        }
    }
}

template <int W, int H, num::Real S = float>
using Grid = std::array<S, static_cast<std::size_t>(W) * H>;

// One row's sum over a cell's span [first, last] of C values per pixel (`pixel(row, x, vals)`
// writes C values in S for pixel x of row), the end pixels weighted by their coverage; kept in
// num::Wide<S> (a cell of a VGA frame sums thousands of grey levels).
template <int C, num::Real S, class PixelFn>
struct PixelSpans {
    using A = num::Wide<S>;
    PixelFn pixel;
    void operator()(const std::uint8_t* row, const Span<S>& sx,
                    std::array<A, static_cast<std::size_t>(C)>& sum) const noexcept {
        std::array<S, static_cast<std::size_t>(C)> v{};
        pixel(row, sx.first, v.data());
        for (std::size_t c = 0; c < v.size(); ++c) sum[c] += A(sx.w_first * v[c]);
        for (int x = sx.first + 1; x < sx.last; ++x) {
            pixel(row, x, v.data());
            for (std::size_t c = 0; c < v.size(); ++c) sum[c] += A(v[c]);
        }
        if (sx.last > sx.first) {
            pixel(row, sx.last, v.data());
            for (std::size_t c = 0; c < v.size(); ++c) sum[c] += A(sx.w_last * v[c]);
        }
    }
    // band[x C + c] += wy v_c(x) for the pixels [0, width) of a row (area_downsample_bands).
    void add_row(const std::uint8_t* row, int width, A wy, A* band) const noexcept {
        std::array<S, static_cast<std::size_t>(C)> v{};
        for (int x = 0; x < width; ++x, band += C) {
            pixel(row, x, v.data());
            for (std::size_t c = 0; c < v.size(); ++c) band[c] += wy * A(v[c]);
        }
    }
};

// The same where the C values are the pixel's own C bytes (luma, or R, G and B), in floating
// point: a cell's inner pixels are summed as integers (exactly), then added to the two ends'
// coverage-weighted values; PixelSpans rounds once per pixel instead. add_row sums a whole row
// into a band of rows (area_downsample_bands).
template <int C, std::floating_point S>
struct ByteSpans {
    using A = num::Wide<S>;
    void operator()(const std::uint8_t* row, const Span<S>& sx,
                    std::array<A, static_cast<std::size_t>(C)>& sum) const noexcept {
        std::array<std::uint32_t, static_cast<std::size_t>(C)> inner{};
        for (int x = sx.first + 1; x < sx.last; ++x) {
            const std::uint8_t* p = row + static_cast<std::ptrdiff_t>(x) * C;
            for (std::size_t c = 0; c < inner.size(); ++c) inner[c] += p[c];
        }
        const std::uint8_t* first = row + static_cast<std::ptrdiff_t>(sx.first) * C;
        const std::uint8_t* last = row + static_cast<std::ptrdiff_t>(sx.last) * C;
        for (std::size_t c = 0; c < inner.size(); ++c) {
            sum[c] += A(sx.w_first * S(first[c])) + A(inner[c]);
            if (sx.last > sx.first) sum[c] += A(sx.w_last * S(last[c]));
        }
    }
    // band[i] += wy row[i] over the row's width C bytes, in blocks of 16 the compiler vectorises
    // (a fixed count, and `band` known not to overlap the row).
    void add_row(const std::uint8_t* row, int width, A wy, A* band) const noexcept {
        constexpr int kBlock = 16;
        const int n = width * C;
        int i = 0;
        for (; i + kBlock <= n; i += kBlock) add_block<kBlock>(row + i, wy, band + i);
        for (; i < n; ++i) band[i] += wy * A(row[i]);
    }
    template <int N>
    static void add_block(const std::uint8_t* __restrict row, A wy, A* __restrict band) noexcept {
        for (int i = 0; i < N; ++i) band[i] += wy * A(row[i]);
    }
};

// Floating point, with a caller's scratch row `band` of at least the image's width times C
// values: each band of rows (one row of cells) is summed down first, every row weighted by its
// coverage in one pass along it (spans.add_row), then across each cell's span, its end pixels
// weighted by their coverage. The sums of the per-cell path (area_downsample_spans without a
// band) in another order, several times faster; for grey and RGB bytes the same means (every
// cell of 400 random images, widths 98 to 320, compared), for values computed per pixel (luma of
// RGB, YUYV's RGB) within float rounding of them (5e-5 of 255 measured).
template <int W, int H, int C, std::floating_point S, class SpanFn>
void area_downsample_bands(const ImageView& img, int top_row,
                           const std::array<Span<S>, static_cast<std::size_t>(W)>& xs,
                           const std::array<Span<S>, static_cast<std::size_t>(H)>& ys,
                           num::Wide<S> cell_area,
                           const std::array<Grid<W, H, S>*, static_cast<std::size_t>(C)>& out,
                           const SpanFn& spans, std::span<num::Wide<S>> band) noexcept {
    using A = num::Wide<S>;
    const auto n = static_cast<std::size_t>(img.width * C);
    for (int cy = 0; cy < H; ++cy) {
        const Span<S>& sy = ys[static_cast<std::size_t>(cy)];
        std::fill_n(band.begin(), n, A{0});
        for (int y = sy.first; y <= sy.last; ++y) {
            const A wy{sy.coverage(y)};
            spans.add_row(img.data + static_cast<std::ptrdiff_t>(top_row + y) * img.stride_bytes,
                          img.width, wy, band.data());
        }
        for (int cx = 0; cx < W; ++cx) {
            const Span<S>& sx = xs[static_cast<std::size_t>(cx)];
            const auto at = [&](int x, int c) { return band[static_cast<std::size_t>(x * C + c)]; };
            for (int c = 0; c < C; ++c) {
                A sum = A(sx.w_first) * at(sx.first, c);
                for (int x = sx.first + 1; x < sx.last; ++x) sum += at(x, c);
                if (sx.last > sx.first) sum += A(sx.w_last) * at(sx.last, c);
                (*out[static_cast<std::size_t>(c)])[static_cast<std::size_t>(cy * W + cx)] =
                    S(sum / cell_area);
            }
        }
    }
}

// Cell means over the W x H cells of the rows [top_row, height) of `img`, of the C values per
// pixel whose span sums `spans` (PixelSpans, ByteSpans) adds up. False (`out` untouched) for an
// unusable image or ROI. In floating point, given a scratch `band` of at least width x C values
// (RoadFeatures keeps one of kBandValues), the rows of a band are summed first
// (area_downsample_bands); else every cell's span of every row is summed on its own.
template <int W, int H, int C, num::Real S, class SpanFn>
bool area_downsample_spans(const ImageView& img, int top_row,
                           const std::array<Grid<W, H, S>*, static_cast<std::size_t>(C)>& out,
                           const SpanFn& spans, std::span<num::Wide<S>> band = {}) noexcept {
    using A = num::Wide<S>;
    if (!img.valid() || top_row < 0 || img.height - top_row < H || img.width < W) return false;
    std::array<Span<S>, static_cast<std::size_t>(W)> xs{};
    std::array<Span<S>, static_cast<std::size_t>(H)> ys{};
    area_spans<W, S>(img.width, xs);
    area_spans<H, S>(img.height - top_row, ys);
    const A cell_area = A(img.width) / A(W) * (A(img.height - top_row) / A(H));
    if constexpr (std::is_floating_point_v<S>) {
        if (band.size() >= static_cast<std::size_t>(img.width) * C) {
            area_downsample_bands<W, H, C, S>(img, top_row, xs, ys, cell_area, out, spans, band);
            return true;
        }
    }
    for (int cy = 0; cy < H; ++cy) {
        const Span<S>& sy = ys[static_cast<std::size_t>(cy)];
        std::array<std::array<A, static_cast<std::size_t>(C)>, static_cast<std::size_t>(W)> acc{};
        for (int y = sy.first; y <= sy.last; ++y) {
            const A wy{sy.coverage(y)};
            const std::uint8_t* row =
                img.data + static_cast<std::ptrdiff_t>(top_row + y) * img.stride_bytes;
            for (int cx = 0; cx < W; ++cx) {
                std::array<A, static_cast<std::size_t>(C)> sum{};
                spans(row, xs[static_cast<std::size_t>(cx)], sum);
                for (std::size_t c = 0; c < sum.size(); ++c)
                    acc[static_cast<std::size_t>(cx)][c] += wy * sum[c];
            }
        }
        for (int cx = 0; cx < W; ++cx)
            for (std::size_t c = 0; c < static_cast<std::size_t>(C); ++c)
                (*out[c])[static_cast<std::size_t>(cy * W + cx)] =
                    S(acc[static_cast<std::size_t>(cx)][c] / cell_area);
    }
    return true;
}

// Cell means of C per-pixel values (`pixel(row, x, vals)`, PixelSpans) over the W x H cells of
// the rows [top_row, height) of `img`. False (`out` untouched) for an unusable image or ROI.
template <int W, int H, int C, num::Real S, class PixelFn>
bool area_downsample_with(const ImageView& img, int top_row,
                          const std::array<Grid<W, H, S>*, static_cast<std::size_t>(C)>& out,
                          PixelFn pixel, std::span<num::Wide<S>> band = {}) noexcept {
    return area_downsample_spans<W, H, C, S>(img, top_row, out,
                                             PixelSpans<C, S, PixelFn>{std::move(pixel)}, band);
}

// Mean intensity (0..255) of each of W x H cells of the rows [top_row, height) of `img`
// (RGB is converted to luma first, BT.601 as OpenCV's RGB2GRAY; YUYV through its RGB); `band`
// as area_downsample_spans'.
template <int W, int H, num::Real S>
bool area_downsample(const ImageView& img, int top_row, Grid<W, H, S>& out,
                     std::span<num::Wide<S>> band = {}) noexcept {
    const auto luma = [](S r, S g, S b) {
        return lit<S>(0.299f) * r + lit<S>(0.587f) * g + lit<S>(0.114f) * b;
    };
    if (img.channels == 2)
        return area_downsample_with<W, H, 1, S>(
            img, top_row, {&out},
            [&](const std::uint8_t* row, int x, S* v) noexcept {
                const Rgb<S> c = yuyv_pixel<S>(row, x);
                v[0] = luma(c.r, c.g, c.b);
            },
            band);
    if constexpr (std::is_floating_point_v<S>) {
        if (img.channels == 1)
            return area_downsample_spans<W, H, 1, S>(img, top_row, {&out}, ByteSpans<1, S>{}, band);
    }
    const int n = img.channels;
    return area_downsample_with<W, H, 1, S>(
        img, top_row, {&out},
        [&](const std::uint8_t* row, int x, S* v) noexcept {
            const std::uint8_t* p = row + x * n;
            v[0] = n == 1 ? S(p[0]) : luma(S(p[0]), S(p[1]), S(p[2]));
        },
        band);
}

// Mean R, G and B (0..255) of each cell; false unless `img` is in colour (RGB or YUYV); `band`
// as area_downsample_spans'.
template <int W, int H, num::Real S>
bool area_downsample_rgb(const ImageView& img, int top_row, Grid<W, H, S>& r, Grid<W, H, S>& g,
                         Grid<W, H, S>& b, std::span<num::Wide<S>> band = {}) noexcept {
    if (img.channels == 2)
        return area_downsample_with<W, H, 3, S>(
            img, top_row, {&r, &g, &b},
            [](const std::uint8_t* row, int x, S* v) noexcept {
                const Rgb<S> c = yuyv_pixel<S>(row, x);
                v[0] = c.r, v[1] = c.g, v[2] = c.b;
            },
            band);
    if (img.channels != 3) return false;
    if constexpr (std::is_floating_point_v<S>)
        return area_downsample_spans<W, H, 3, S>(img, top_row, {&r, &g, &b}, ByteSpans<3, S>{},
                                                 band);
    return area_downsample_with<W, H, 3, S>(img, top_row, {&r, &g, &b},
                                            [](const std::uint8_t* row, int x, S* v) noexcept {
                                                const std::uint8_t* p = row + 3 * x;
                                                v[0] = S(p[0]), v[1] = S(p[1]), v[2] = S(p[2]);
                                            });
}

// Luma of pixel x of a row (BT.601; YUYV carries it as Y).
template <num::Real S = float>
[[nodiscard]] inline S luma_at(const ImageView& img, const std::uint8_t* row, int x) noexcept {
    if (img.channels == 1) return S(row[x]);
    if (img.channels == 2) return S(row[2 * x]);
    const std::uint8_t* p = row + 3 * x;
    return lit<S>(0.299f) * S(p[0]) + lit<S>(0.587f) * S(p[1]) + lit<S>(0.114f) * S(p[2]);
}

// Texture energy of each cell: the mean absolute luma gradient (forward differences across
// and down, |dx| + |dy|, in grey levels per pixel) over the cell's pixels, divided by the
// cell's mean luma (plus kTextureFloor) so that exposure does not change it. Rows
// [top_row, height); false (`out` untouched) for an unusable image or ROI.
inline constexpr float kTextureFloor = 8.f;
template <int W, int H, num::Real S>
bool area_texture(const ImageView& img, int top_row, Grid<W, H, S>& out) noexcept {
    Grid<W, H, S> mean{};
    const std::uint8_t* end = img.data + static_cast<std::ptrdiff_t>(img.height) * img.stride_bytes;
    if (!area_downsample_with<W, H, 2, S>(
            img, top_row, {&out, &mean}, [&](const std::uint8_t* row, int x, S* v) noexcept {
                const S here = luma_at<S>(img, row, x);
                const S right = x + 1 < img.width ? luma_at<S>(img, row, x + 1) : here;
                const std::uint8_t* below = row + img.stride_bytes;
                const S down = below < end ? luma_at<S>(img, below, x) : here;
                v[0] = num::abs(right - here) + num::abs(down - here);
                v[1] = here;
            }))
        return false;
    for (std::size_t i = 0; i < out.size(); ++i)
        out[i] = out[i] / (mean[i] + lit<S>(kTextureFloor));
    return true;
}

// Chromaticity of a cell from its mean colour, unchanged when light scales R, G and B
// alike (shadows, exposure): excess green (2G - R - B) / (R + G + B) (grass against a grey
// road) and (R - B) / (R + G + B) (warm against cold: dirt, cones). 0 for a black cell.
template <num::Real S = float>
struct Chroma {
    S excess_green{0}, red_blue{0};
    static constexpr float kDark = 12.f;  // R + G + B below this: too dark to tell a colour
    [[nodiscard]] static Chroma of(S r, S g, S b) noexcept {
        const S sum = r + g + b;
        if (!(sum >= lit<S>(kDark))) return {};
        return {(lit<S>(2.f) * g - r - b) / sum, (r - b) / sum};
    }
};

// The learner's view of one frame: every cell of a W x H grid coded in Pix channels (sparse,
// 2 or 3 active per cell and plane), and a (W/2) x (H/2) thumbnail per thumbnail plane in 0..1 plus
// a bias term for the local regressions. All in scalar S: float, or a fixed-point format
// (q16_16: core/numeric/README.md). In fixed point every per-pixel and per-cell step is
// integer; only the cells' spans (area_spans: W + H of them a frame) are worked out in double.
// - Plane 0 is luma over 0..255. With NormaliseGain it is scaled to a mean of kGainMean
//   first, so a brighter or darker scene (sun, cloud, exposure) gives the same features.
// - With WithChroma two more planes follow: excess green and red-blue chromaticity (Chroma,
//   each over kChromaLo..kChromaHi), which shadows do not change; the thumbnail then holds
//   excess green (a luma-only camera: luma). A luma-only camera gives chroma 0 everywhere
//   (no information).
// - With WithTexture a plane of texture energy follows (area_texture, over 0..kTextureHi): a
//   road that differs from its verge by its grain alone (gravel in grass of the same grey).
// - In every plane a cell's code leaves out the channels at or below kCodeFloor
//   (CodeFloorThousandths / 1000, default 0.05) and tapers those up to twice it: the far tail of a
//   cos² code (the third channel, 0..1/4, where the value lies nearly half a channel from the other
//   two) says next to nothing about the cell, yet would vote with the full weight of what that
//   input channel learnt from cells at its centre. The two nearest channels (each >= 1/4) always
//   stay.
// - With WithContrast a plane of local contrast follows: each cell's luma minus the mean of
//   its grid row (one distance band), over -kContrastRange..kContrastRange grey levels: a road
//   a few levels brighter or darker than its verge, which the 0..255 code resolves only to a
//   fraction of a channel.
template <int W, int H, int Pix, bool NormaliseGain = false, bool WithChroma = false,
          bool WithTexture = false, bool WithContrast = false, num::Real S = float,
          int CodeFloorThousandths = 50>
struct RoadFeatures {
    static constexpr float kGainMean = 110.f;
    static constexpr float kChromaLo = -0.4f, kChromaHi = 0.6f;
    static constexpr float kTextureHi = 0.8f;
    static constexpr float kContrastRange = 32.f;
    // The code's far tail left out (SparseInput::add's tail floor; 0 keeps every channel).
    // Measured with `solar bench peers` (README): on its held-out track the concrete's red-blue
    // code reached channel 4 with values of 0.01, where that channel had learnt from the dirt
    // beside it; 60 such tails outvoted the road's edges and held the steering straight through
    // the bends (unimodal RMSE 0.110 there; 0.066 with this floor of 0.05).
    // (In thousandths: clang 14 takes no float template argument.)
    static constexpr float kCodeFloor = static_cast<float>(CodeFloorThousandths) / 1000.f;
    static_assert(CodeFloorThousandths >= 0 && CodeFloorThousandths < 125,
                  "the two nearest channels (>= 1/4) stay");
    static_assert(W % 2 == 0 && H % 2 == 0, "the thumbnail halves the grid");
    using Scalar = S;
    static constexpr int kCells = W * H;
    static constexpr int kPixelChannels = Pix;  // channels per cell and plane
    static constexpr int kPlanes =
        1 + (WithChroma ? 2 : 0) + (WithTexture ? 1 : 0) + (WithContrast ? 1 : 0);
    static constexpr int kTexturePlane = WithChroma ? 3 : 1;  // its index, WithTexture only
    static constexpr int kContrastPlane = kTexturePlane + (WithTexture ? 1 : 0);  // WithContrast
    static constexpr int kInputs = kCells * Pix * kPlanes;
    static constexpr int kThumbW = W / 2, kThumbH = H / 2;
    static constexpr int kThumbPlanes = 1;
    static constexpr int kRegressors = kThumbW * kThumbH * kThumbPlanes + 1;
    using Input = learn::SparseInput<S, kInputs, 3 * kCells * kPlanes>;
    using Thumb = Eigen::Matrix<S, kRegressors, 1>;
    using Cells = Grid<W, H, S>;

    // How many values (pixels times values per pixel) a frame's row may hold for the rows of a
    // band of cells to be summed first (area_downsample_bands: 682 RGB or YUYV pixels, 2048 grey
    // ones); floating point only. A wider frame, and fixed point, are summed per cell.
    static constexpr std::size_t kBandValues = std::is_floating_point_v<S> ? 2048 : 0;

    Cells grid{};                      // luma (after gain normalisation)
    Cells excess_green{}, red_blue{};  // chromaticity (WithChroma only)
    Cells texture{};                   // texture energy (WithTexture only)
    Cells contrast{};                  // luma minus its row's mean (WithContrast only)
    Input input;
    Thumb thumb = Thumb::Zero();

    // Fills everything from `img`, cells taken from the rows below `top_row`.
    bool compute(const ImageView& img, int top_row) noexcept {
        using A = num::Wide<S>;  // sums over a row or the whole grid
        using Code = channels::Encoder<channels::Cos2Basis, channels::LinearLayout<S, Pix>>;
        static constexpr Code kPixel{{lit<S>(0.f), lit<S>(255.f)}};
        static constexpr Code kChromaCode{{lit<S>(kChromaLo), lit<S>(kChromaHi)}};
        static constexpr S kFloor = lit<S>(kCodeFloor);
        input.clear();
        if (!downsample(img, top_row)) {
            input.valid = false;
            return false;
        }
        if constexpr (WithTexture) {
            if (!area_texture<W, H>(img, top_row, texture)) {
                input.valid = false;
                return false;
            }
        }
        if constexpr (NormaliseGain) {
            A sum{0};
            for (const S v : grid) sum += A(v);
            const S gain = lit<S>(kGainMean) / std::max(S{1}, S(sum / A(kCells)));
            for (S& v : grid) v = std::min(lit<S>(255.f), v * gain);
        }
        for (int i = 0; i < kCells; ++i)
            input.add(kPixel.encode(grid[static_cast<std::size_t>(i)]), i * Pix, kFloor);
        if constexpr (WithChroma) {
            for (int i = 0; i < kCells; ++i) {
                const auto c = static_cast<std::size_t>(i);
                input.add(kChromaCode.encode(excess_green[c]), (kCells + i) * Pix, kFloor);
                input.add(kChromaCode.encode(red_blue[c]), (2 * kCells + i) * Pix, kFloor);
            }
        }
        if constexpr (WithTexture) {
            static constexpr Code kTextureCode{{lit<S>(0.f), lit<S>(kTextureHi)}};
            for (int i = 0; i < kCells; ++i)
                input.add(kTextureCode.encode(
                              std::min(texture[static_cast<std::size_t>(i)], lit<S>(kTextureHi))),
                          (kTexturePlane * kCells + i) * Pix, kFloor);
        }
        if constexpr (WithContrast) {
            static constexpr Code kContrastCode{{-lit<S>(kContrastRange), lit<S>(kContrastRange)}};
            for (int y = 0; y < H; ++y) {
                A row_sum{0};
                for (int x = 0; x < W; ++x) row_sum += A(grid[static_cast<std::size_t>(y * W + x)]);
                const S row_mean = S(row_sum / A(W));
                for (int x = 0; x < W; ++x) {
                    const auto i = static_cast<std::size_t>(y * W + x);
                    contrast[i] = std::clamp(grid[i] - row_mean, -lit<S>(kContrastRange),
                                             lit<S>(kContrastRange));
                    input.add(kContrastCode.encode(contrast[i]),
                              (kContrastPlane * kCells + static_cast<int>(i)) * Pix, kFloor);
                }
            }
        }
        // A grey camera has no chromaticity: its thumbnail is luma, else the regressions
        // would see a constant.
        if (!WithChroma || !colour(img))
            thumbnail(grid, 0, [](S v) { return v / lit<S>(255.f); });
        else
            thumbnail(excess_green, 0, [](S v) {
                return std::clamp((v - lit<S>(kChromaLo)) / (lit<S>(kChromaHi) - lit<S>(kChromaLo)),
                                  S{0}, S{1});
            });
        thumb(kRegressors - 1) = S{1};
        return input.valid;
    }

private:
    std::array<num::Wide<S>, kBandValues> band_{};  // the downsampling's scratch row

    [[nodiscard]] static bool colour(const ImageView& img) noexcept {
        return img.channels == 3 || img.channels == 2;  // RGB or YUYV
    }
    bool downsample(const ImageView& img, int top_row) noexcept {
        if constexpr (WithChroma) {
            if (colour(img)) {
                Cells& r = excess_green;  // R, G, B in the chroma grids and the luma grid
                Cells& g = grid;
                Cells& b = red_blue;
                if (!area_downsample_rgb<W, H>(img, top_row, r, g, b, band_)) return false;
                for (std::size_t i = 0; i < grid.size(); ++i) {
                    const S rr = r[i], gg = g[i], bb = b[i];
                    const Chroma<S> c = Chroma<S>::of(rr, gg, bb);
                    grid[i] =
                        lit<S>(0.299f) * rr + lit<S>(0.587f) * gg + lit<S>(0.114f) * bb;  // BT.601
                    excess_green[i] = c.excess_green;
                    red_blue[i] = c.red_blue;
                }
                return true;
            }
            excess_green.fill(S{0});
            red_blue.fill(S{0});
        }
        return area_downsample<W, H>(img, top_row, grid, band_);
    }

    // Averaging 2 x 2 equal cells is the area downsampling of the same rows to half size.
    template <class Scale>
    void thumbnail(const Cells& g, int offset, Scale scale) noexcept {
        for (int ty = 0; ty < kThumbH; ++ty)
            for (int tx = 0; tx < kThumbW; ++tx) {
                const auto at = [&](int x, int y) {
                    return g[static_cast<std::size_t>(y * W + x)];
                };
                const S m = at(2 * tx, 2 * ty) + at(2 * tx + 1, 2 * ty) + at(2 * tx, 2 * ty + 1) +
                            at(2 * tx + 1, 2 * ty + 1);
                thumb(offset + ty * kThumbW + tx) = scale(m / lit<S>(4.f));
            }
    }
};

}  // namespace solar::features
