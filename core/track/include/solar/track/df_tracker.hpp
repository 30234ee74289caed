// The channel distribution-field tracker (ALGORITHMS.md 6; the lab's EDFT): a target patch as
// per-pixel cos² intensity codes smoothed at two scales, compared by weighted L1, found by
// coarse-to-fine greedy descent from a motion-predicted start, learned with the power update.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "solar/channels/channels.hpp"
#include "solar/features/road_features.hpp"

namespace solar::track {

// An axis-aligned box in frame pixels: top-left corner and size.
struct Box {
    float x = 0, y = 0, w = 0, h = 0;
    [[nodiscard]] float cx() const noexcept { return x + w / 2; }
    [[nodiscard]] float cy() const noexcept { return y + h / 2; }
    [[nodiscard]] bool valid() const noexcept {
        return std::isfinite(x) && std::isfinite(y) && std::isfinite(w) && std::isfinite(h) &&
               w >= 1 && h >= 1;
    }
};

// Intersection over union of two boxes (0 when either is empty).
[[nodiscard]] inline float iou(const Box& a, const Box& b) noexcept {
    const float ix = std::min(a.x + a.w, b.x + b.w) - std::max(a.x, b.x);
    const float iy = std::min(a.y + a.h, b.y + b.h) - std::max(a.y, b.y);
    if (!(ix > 0) || !(iy > 0)) return 0;
    const float inter = ix * iy, uni = a.w * a.h + b.w * b.h - inter;
    return uni > 0 ? inter / uni : 0;
}

// How a candidate's field is compared with the model's, pixel by pixel (L1 of the normalised
// channel vectors), and how the pixels are weighted [thesis: the two weighted schemes].
enum class Compare : std::uint8_t {
    kPlain,      // every pixel alike (the ablation's baseline)
    kSpread,     // by the inverse spread (standard deviation, in channels) of the model pixel
    kCoherence,  // by the model pixel's coherence plus a constant
};

[[nodiscard]] constexpr const char* to_string(Compare c) noexcept {
    switch (c) {
        case Compare::kPlain:
            return "plain";
        case Compare::kSpread:
            return "spread";
        case Compare::kCoherence:
            return "coherence";
    }
    return "unknown";
}

struct TrackParams {
    float learn_rate = 0.05f;  // λ of the power update [thesis: 0.05]
    float q = 4.f;  // power of the update: 1 = running mean (EDFT), large = max [thesis: 4]
    Compare compare = Compare::kCoherence;  // measured best (tools/solar/track_cmd.cpp)
    float sigma_fine = 1.f;         // spatial smoothing of the fine field, patch pixels [thesis: 1]
    float sigma_coarse = 2.f;       // ... and of the coarse one, searched first [thesis: 2]
    float coherence_bias = 0.1f;    // the constant added to a pixel's coherence (kCoherence) [ours]
    float spread_floor = 0.25f;     // the smallest spread a pixel is weighted by, channels [ours]
    float motion_gain = 1.f;        // the start is the last position + gain × the motion [ours]
    float motion_smoothing = 0.5f;  // the motion: a running mean of the last ones, this rate [ours]
    // Also descend from the best of a grid of starts this far apart (patch pixels; 0: no) [ours].
    int grid_step = 6;
    // Also try the box this much larger and smaller each frame (0: its size stays, as in the
    // thesis' tracker) [ours].
    float scale_step = 0;

    [[nodiscard]] bool valid() const noexcept {
        return learn_rate > 0 && learn_rate <= 1 && q >= 1 && q <= 16 && sigma_fine > 0 &&
               sigma_fine <= 2 && sigma_coarse > 0 && sigma_coarse <= 2 && coherence_bias > 0 &&
               std::isfinite(coherence_bias) && spread_floor > 0 && std::isfinite(spread_floor) &&
               motion_gain >= 0 && motion_gain <= 2 && motion_smoothing > 0 &&
               motion_smoothing <= 1 && grid_step >= 0 && scale_step >= 0 && scale_step <= 0.5f;
    }
};

enum class TrackStatus : std::uint8_t {
    kOk,
    kNotStarted,  // track() before a successful init()
    kBadFrame,    // a null, empty or malformed image
    kBadBox,      // init() with a box that is empty, not finite or outside the frame
    kBadParams,
};

struct TrackResult {
    TrackStatus status = TrackStatus::kNotStarted;
    Box box;              // where the target is now (frame pixels)
    float distance = 0;   // weighted L1 distance at the fine scale there, 0 (same) .. 2
    float coherence = 0;  // the model's mean pixel coherence after the update, 0 .. 1
    int evaluations = 0;  // shifts compared this frame, both scales
    [[nodiscard]] bool ok() const noexcept { return status == TrackStatus::kOk; }
};

// W x H: the patch the target is resampled to (patch pixels; a box of any size maps onto it).
// N: intensity channels per pixel. R: the search radius around the start, patch pixels.
// All memory is inside the object (64 bytes a pixel of the search area, its margin and the
// patch: about 1.2 MB at the defaults); keep it in static storage or allocate it once.
template <int W = 32, int H = 32, int N = 15, int R = 12>
class DfTracker {
    static_assert(W >= 4 && H >= 4 && R >= 1, "a patch of at least 4 x 4 and a radius of 1");
    static_assert(N >= 3 && N <= 16, "3 to 16 channels (one packet of 16 floats per pixel)");

public:
    static constexpr int kPatchW = W, kPatchH = H, kChannels = N, kRadius = R;
    static constexpr int kStride = 16;  // floats per pixel: N channels, zero padded
    static constexpr int kMargin = 6;   // 3 σ of the widest smoothing (σ ≤ 2)
    static constexpr int kSearchW = W + 2 * R, kSearchH = H + 2 * R;  // shifts -R .. R
    static constexpr int kRawW = kSearchW + 2 * kMargin, kRawH = kSearchH + 2 * kMargin;
    static constexpr int kShifts = 2 * R + 1;
    enum Scale : int { kFine = 0, kCoarse = 1 };

    using Pixel = Eigen::Array<float, kStride, 1>;

    DfTracker() noexcept {
        (void)set_params(TrackParams{});
        forget_shifts();
    }

    [[nodiscard]] const TrackParams& params() const noexcept { return params_; }
    // Before the first init() only: false, and nothing changes, once tracking (the model's powers
    // are q's, its fields the kernels'; another tracker for other parameters) or for invalid ones.
    bool set_params(const TrackParams& p) noexcept {
        if (started_ || !p.valid()) return false;
        params_ = p;
        make_kernel(p.sigma_fine, kernel_[kFine]);
        make_kernel(p.sigma_coarse, kernel_[kCoarse]);
        return true;
    }

    [[nodiscard]] bool started() const noexcept { return started_; }
    [[nodiscard]] const Box& box() const noexcept { return box_; }
    [[nodiscard]] std::uint64_t updates() const noexcept { return updates_; }

    // Starts tracking the target inside `box` of `frame`: the model is its field there.
    // A refused init leaves a running track as it was.
    TrackStatus init(const features::ImageView& frame, const Box& box) noexcept {
        if (!frame.valid()) return TrackStatus::kBadFrame;
        if (!box.valid() || box.x + box.w <= 0 || box.y + box.h <= 0 ||
            box.x >= float(frame.width) || box.y >= float(frame.height) ||
            box.w > float(frame.width) || box.h > float(frame.height))
            return TrackStatus::kBadBox;
        started_ = false;
        box_ = box;
        velocity_x_ = velocity_y_ = 0;
        prepare(frame, box.cx(), box.cy());
        for (int s = 0; s < 2; ++s) {
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x) {
                    const Pixel f = field_px(s, x + R, y + R);
                    model_q_[s][idx(x, y)] = power(f);
                    model_[s][idx(x, y)] = f;
                }
            refresh_weights(s);
        }
        updates_ = 0;
        started_ = true;
        return TrackStatus::kOk;
    }

    // Finds the target in the next frame and learns its appearance there.
    TrackResult track(const features::ImageView& frame) noexcept {
        TrackResult r;
        if (!started_) return r;
        if (!frame.valid()) {
            r.status = TrackStatus::kBadFrame;
            r.box = box_;
            return r;
        }
        const float sx = box_.w / W, sy = box_.h / H;
        // The search area is centred on the motion-predicted position, a whole number of patch
        // pixels from the last one, so that shift (-pdx, -pdy) is "no motion" exactly.
        const int pdx = round_int(params_.motion_gain * velocity_x_ / sx);
        const int pdy = round_int(params_.motion_gain * velocity_y_ / sy);
        prepare(frame, box_.cx() + float(pdx) * sx, box_.cy() + float(pdy) * sy);
        // Coarse scale first, from whichever is closer: the prediction or, where it is within
        // the search area, no motion.
        int bx = 0, by = 0;
        if ((pdx != 0 || pdy != 0) && std::abs(pdx) <= R && std::abs(pdy) <= R &&
            distance(kCoarse, -pdx, -pdy) < distance(kCoarse, 0, 0)) {
            bx = -pdx;
            by = -pdy;
        }
        descend(kCoarse, bx, by);
        // A jump the prediction did not foresee (a shaken camera) lies outside that descent's
        // basin: descend also from the closest of a grid of starts over the search area, and
        // keep the lower of the two minima.
        if (params_.grid_step > 0) {
            const int step = params_.grid_step, reach = R / step * step;
            int gx = 0, gy = 0;
            float g_best = std::numeric_limits<float>::infinity();
            for (int y = -reach; y <= reach; y += step)
                for (int x = -reach; x <= reach; x += step)
                    if (const float d = distance(kCoarse, x, y); d < g_best) {
                        g_best = d;
                        gx = x;
                        gy = y;
                    }
            descend(kCoarse, gx, gy);
            if (distance(kCoarse, gx, gy) < distance(kCoarse, bx, by)) {
                bx = gx;
                by = gy;
            }
        }
        descend(kFine, bx, by);
        int evaluations = evaluations_;
        float d = distance(kFine, bx, by);
        const float new_cx = box_.cx() + float(pdx + bx) * sx;
        const float new_cy = box_.cy() + float(pdy + by) * sy;
        const float a = params_.motion_smoothing;
        // A lost target must not fling the search away: at most twice the radius a frame.
        velocity_x_ =
            std::clamp((1 - a) * velocity_x_ + a * (new_cx - box_.cx()), -2 * R * sx, 2 * R * sx);
        velocity_y_ =
            std::clamp((1 - a) * velocity_y_ + a * (new_cy - box_.cy()), -2 * R * sy, 2 * R * sy);
        if (params_.scale_step > 0) {
            // The box a step larger and a step smaller, centred where it was found; a size is
            // taken if it is closer by a margin (a smaller box inside an even region would
            // always fit a little better), and learnt where it was sampled [ours].
            const float w0 = box_.w, h0 = box_.h;
            float best_w = w0, best_h = h0, last_w = w0;
            d *= 1 - kScaleMargin;
            for (const float f : {1 + params_.scale_step, 1 / (1 + params_.scale_step)}) {
                const float w = w0 * f, h = h0 * f;
                if (w < 4 || h < 4 || w > float(frame.width) || h > float(frame.height)) continue;
                box_.w = w;
                box_.h = h;
                prepare(frame, new_cx, new_cy);
                last_w = w;
                evaluations += 1;
                if (const float df = distance(kFine, 0, 0); df < d) {
                    d = df;
                    best_w = w;
                    best_h = h;
                }
            }
            if (best_w == w0) d /= 1 - kScaleMargin;
            box_.w = best_w;
            box_.h = best_h;
            if (best_w != last_w) prepare(frame, new_cx, new_cy);  // the chosen size's field
            bx = by = 0;
        }
        r.evaluations = evaluations;
        r.distance = d;
        learn(bx, by);
        box_.x = new_cx - box_.w / 2;
        box_.y = new_cy - box_.h / 2;
        r.box = box_;
        r.coherence = mean_coherence_;
        r.status = TrackStatus::kOk;
        return r;
    }

    // ---- the steps, public for tests and tools ----------------------------------------------

    // Samples the search area of `frame` centred at (cx, cy) (frame pixels) at the box's scale,
    // codes and smooths it: afterwards field(s, x, y) holds both scales' fields. Call init()
    // or track() for tracking; this alone changes no model.
    void prepare(const features::ImageView& frame, float cx, float cy) noexcept {
        const float sx = box_.w / W, sy = box_.h / H;
        // At most kMaxTaps a side: a box many times the patch is sampled sparser (the smoothing
        // still averages), so a frame's cost stays bounded.
        const int taps_x = std::clamp(static_cast<int>(std::ceil(sx - 0.25f)), 1, kMaxTaps);
        const int taps_y = std::clamp(static_cast<int>(std::ceil(sy - 0.25f)), 1, kMaxTaps);
        const float x0 = cx - float(kRawW) / 2 * sx, y0 = cy - float(kRawH) / 2 * sy;
        for (int v = 0; v < kRawH; ++v)
            for (int u = 0; u < kRawW; ++u) {
                // The mean of taps_x x taps_y bilinear samples over the patch pixel's footprint.
                float sum = 0;
                for (int j = 0; j < taps_y; ++j)
                    for (int i = 0; i < taps_x; ++i)
                        sum +=
                            sample(frame, x0 + (float(u) + (float(i) + 0.5f) / float(taps_x)) * sx,
                                   y0 + (float(v) + (float(j) + 0.5f) / float(taps_y)) * sy);
                luma_[v * kRawW + u] = sum / float(taps_x * taps_y);
            }
        for (int i = 0; i < kRawW * kRawH; ++i) raw_[i] = code(luma_[i]);
        for (int s = 0; s < 2; ++s) smooth(kernel_[s], field_[s]);
        forget_shifts();
    }

    // The field at search-area pixel (x, y), 0 <= x < kSearchW: channel k of its unit-sum code.
    [[nodiscard]] float field(int s, int x, int y, int k) const noexcept {
        return field_[s][y * kSearchW + x](k);
    }
    // The model at patch pixel (x, y), normalised to unit sum, and the weight it compares with.
    [[nodiscard]] float model(int s, int x, int y, int k) const noexcept {
        return model_[s][idx(x, y)](k);
    }
    [[nodiscard]] float weight(int s, int x, int y) const noexcept { return weight_[s][idx(x, y)]; }
    // The weighted L1 distance between the model and the candidate at shift (dx, dy) from the
    // centre of the search area (|dx|, |dy| <= R): sum of w·|model - field| over sum of w.
    // Remembered per shift until the next prepare().
    [[nodiscard]] float distance(int s, int dx, int dy) noexcept {
        float& memo = memo_[s][(dy + R) * kShifts + (dx + R)];
        if (!std::isnan(memo)) return memo;
        ++evaluations_;
        float total = 0;
        for (int y = 0; y < H; ++y) {
            const Pixel* f = &field_[s][(y + R + dy) * kSearchW + R + dx];
            const Pixel* m = &model_[s][idx(0, y)];
            const float* w = &weight_[s][idx(0, y)];
            for (int x = 0; x < W; ++x) total += w[x] * (m[x] - f[x]).abs().sum();
        }
        memo = total;
        return total;
    }

private:
    static constexpr int idx(int x, int y) noexcept { return y * W + x; }
    static int round_int(float v) noexcept {
        return std::isfinite(v) ? static_cast<int>(std::lround(std::clamp(v, -1e5f, 1e5f))) : 0;
    }

    struct Kernel {
        float tap[2 * kMargin + 1]{};
    };
    static void make_kernel(float sigma, Kernel& k) noexcept {
        float sum = 0;
        for (int i = -kMargin; i <= kMargin; ++i) {
            const float g = std::abs(i) <= static_cast<int>(std::ceil(3 * sigma))
                                ? std::exp(-float(i * i) / (2 * sigma * sigma))
                                : 0.f;
            k.tap[i + kMargin] = g;
            sum += g;
        }
        for (float& t : k.tap) t /= sum;
    }

    // A luma value of the frame at real position (x, y), bilinear, the border repeated.
    static float sample(const features::ImageView& f, float x, float y) noexcept {
        x = std::clamp(x - 0.5f, 0.f, float(f.width - 1));
        y = std::clamp(y - 0.5f, 0.f, float(f.height - 1));
        const int x0 = std::min(static_cast<int>(x), f.width - 1);
        const int y0 = std::min(static_cast<int>(y), f.height - 1);
        const int x1 = std::min(x0 + 1, f.width - 1), y1 = std::min(y0 + 1, f.height - 1);
        const float ax = x - float(x0), ay = y - float(y0);
        const float top = (1 - ax) * luma(f, x0, y0) + ax * luma(f, x1, y0);
        const float bottom = (1 - ax) * luma(f, x0, y1) + ax * luma(f, x1, y1);
        return (1 - ay) * top + ay * bottom;
    }
    static float luma(const features::ImageView& f, int x, int y) noexcept {
        const std::uint8_t* row = f.data + static_cast<std::ptrdiff_t>(y) * f.stride_bytes;
        if (f.channels == 1) return float(row[x]);
        if (f.channels == 2) return float(row[2 * x]);  // YUYV: the pixel's own Y
        const std::uint8_t* p = row + 3 * x;
        return 0.299f * float(p[0]) + 0.587f * float(p[1]) + 0.114f * float(p[2]);
    }

    // A grey level's cos² code over 0 .. 255 in N channels, scaled to unit sum.
    Pixel code(float grey) const noexcept {
        Pixel p = Pixel::Zero();
        const auto c = encoder_.encode(grey);
        for (int k = 0; k < 3; ++k) p(c.index(k)) = c.weight[static_cast<std::size_t>(k)] * kUnit;
        return p;
    }

    // raw_ (kRawW x kRawH) smoothed by the separable kernel into a field (kSearchW x kSearchH).
    void smooth(const Kernel& k, Pixel* out) noexcept {
        for (int v = 0; v < kRawH; ++v)
            for (int x = 0; x < kSearchW; ++x) {
                Pixel acc = Pixel::Zero();
                const Pixel* src = &raw_[v * kRawW + x];
                for (int t = 0; t <= 2 * kMargin; ++t)
                    if (k.tap[t] != 0) acc += k.tap[t] * src[t];
                rows_[v * kSearchW + x] = acc;
            }
        for (int y = 0; y < kSearchH; ++y)
            for (int x = 0; x < kSearchW; ++x) {
                Pixel acc = Pixel::Zero();
                for (int t = 0; t <= 2 * kMargin; ++t)
                    if (k.tap[t] != 0) acc += k.tap[t] * rows_[(y + t) * kSearchW + x];
                out[y * kSearchW + x] = acc;
            }
    }

    const Pixel& field_px(int s, int x, int y) const noexcept {
        return field_[s][y * kSearchW + x];
    }

    Pixel power(const Pixel& f) const noexcept {
        if (params_.q == 1.f) return f;
        if (params_.q == 2.f) return f.square();
        if (params_.q == 4.f) return f.square().square();
        return f.pow(params_.q);
    }
    Pixel root(const Pixel& f) const noexcept {
        if (params_.q == 1.f) return f;
        if (params_.q == 2.f) return f.sqrt();
        if (params_.q == 4.f) return f.sqrt().sqrt();
        return f.pow(1.f / params_.q);
    }

    void forget_shifts() noexcept {
        for (auto& m : memo_)
            std::fill(std::begin(m), std::end(m), std::numeric_limits<float>::quiet_NaN());
        evaluations_ = 0;
    }

    // Greedy descent over one-pixel shifts (8 neighbours) from (x, y) while the distance falls.
    void descend(int s, int& x, int& y) noexcept {
        float best = distance(s, x, y);
        for (;;) {
            int nx = x, ny = y;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int cx = x + dx, cy = y + dy;
                    if ((dx == 0 && dy == 0) || cx < -R || cx > R || cy < -R || cy > R) continue;
                    const float d = distance(s, cx, cy);
                    if (d < best) {
                        best = d;
                        nx = cx;
                        ny = cy;
                    }
                }
            if (nx == x && ny == y) return;
            x = nx;
            y = ny;
        }
    }

    // The power update of both scales' models with the candidate at shift (dx, dy).
    void learn(int dx, int dy) noexcept {
        const float a = params_.learn_rate;
        for (int s = 0; s < 2; ++s) {
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x) {
                    Pixel& mq = model_q_[s][idx(x, y)];
                    mq = (1 - a) * mq + a * power(field_px(s, x + R + dx, y + R + dy));
                    mq = (mq < kTiny).select(Pixel::Zero(), mq);
                    const Pixel m = root(mq);
                    const float sum = m.sum();
                    model_[s][idx(x, y)] = sum > 0 ? Pixel(m / sum) : Pixel::Zero();
                }
            refresh_weights(s);
        }
        ++updates_;
    }

    // A unit-sum pixel's coherence: that of its strongest 3-channel window times the window's
    // share of the mass (so a pixel split between two grey levels is not coherent) [ours].
    static float pixel_coherence(const Pixel& m) noexcept {
        int best = 0;
        float best_sum = -1;
        for (int l = 0; l + 2 < N; ++l) {
            const float sum = m(l) + m(l + 1) + m(l + 2);
            if (sum > best_sum) {
                best_sum = sum;
                best = l;
            }
        }
        return channels::detail::window_coherence(m(best), m(best + 1), m(best + 2)) * best_sum;
    }
    // The standard deviation of a unit-sum pixel's channel distribution, in channels.
    static float pixel_spread(const Pixel& m) noexcept {
        float mean = 0;
        for (int k = 0; k < N; ++k) mean += float(k) * m(k);
        float var = 0;
        for (int k = 0; k < N; ++k) var += (float(k) - mean) * (float(k) - mean) * m(k);
        return std::sqrt(std::max(var, 0.f));
    }

    void refresh_weights(int s) noexcept {
        float total = 0, coherence = 0;
        for (int i = 0; i < W * H; ++i) {
            const Pixel& m = model_[s][i];
            const float kappa = pixel_coherence(m);
            coherence += kappa;
            float w = 1;
            if (params_.compare == Compare::kSpread)
                w = 1 / std::max(pixel_spread(m), params_.spread_floor);
            else if (params_.compare == Compare::kCoherence)
                w = kappa + params_.coherence_bias;
            weight_[s][i] = w;
            total += w;
        }
        // Weights sum to 1, so a distance is a mean over the patch (0 .. 2).
        if (!(total > 0)) total = 1;
        for (float& w : weight_[s]) w /= total;
        if (s == kFine) mean_coherence_ = coherence / float(W * H);
    }

    static constexpr float kUnit = 1.f / 1.5f;    // a cos² code's channels sum to 3/2
    static constexpr float kScaleMargin = 0.03f;  // another size must be this much closer
    static constexpr int kMaxTaps = 4;            // bilinear samples a patch pixel, a side
    static constexpr float kTiny = std::numeric_limits<float>::min();  // below: 0, no subnormals

    TrackParams params_;
    channels::Encoder<channels::Cos2Basis, channels::LinearLayout<float, N>> encoder_{{0.f, 255.f}};
    Kernel kernel_[2]{};
    bool started_ = false;
    Box box_;
    float velocity_x_ = 0, velocity_y_ = 0;  // frame pixels per frame
    std::uint64_t updates_ = 0;
    int evaluations_ = 0;
    float mean_coherence_ = 0;

    // Plain arrays: indexed by int, as the loops count.
    static constexpr std::size_t size(int n) noexcept { return static_cast<std::size_t>(n); }
    float luma_[size(kRawW * kRawH)]{};
    Pixel raw_[size(kRawW * kRawH)];
    Pixel rows_[size(kSearchW * kRawH)];
    Pixel field_[2][size(kSearchW * kSearchH)];
    Pixel model_q_[2][size(W * H)];   // the model's powers, M^q
    Pixel model_[2][size(W * H)];     // M, normalised to unit sum
    float weight_[2][size(W * H)]{};  // normalised to unit sum
    float memo_[2][size(kShifts * kShifts)]{};
};

}  // namespace solar::track
