// The distribution-field tracker against a straightforward dense reference (the field, the
// weights, the distance) and on cases with known answers: a pure translation is found exactly,
// a constant patch has no preferred shift, the q = 1 update is the running mean.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <solar/track/df_tracker.hpp>
#include <vector>

namespace solar::track::test {
namespace {

using Tracker = DfTracker<16, 16, 15, 6>;  // small, so the dense reference stays quick

// A grey image with structure at several scales (value noise), the same for the same seed.
struct Image {
    int width = 0, height = 0;
    std::vector<std::uint8_t> pixels;
    [[nodiscard]] features::ImageView view() const {
        return {pixels.data(), width, height, width, 1};
    }
    [[nodiscard]] std::uint8_t at(int x, int y) const {
        x = std::clamp(x, 0, width - 1);
        y = std::clamp(y, 0, height - 1);
        return pixels[static_cast<std::size_t>(y * width + x)];
    }
};

Image texture(int width, int height, unsigned seed, double contrast = 1.0, double noise = 25) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    const int cell = 7;
    const int gw = width / cell + 2, gh = height / cell + 2;
    std::vector<double> grid(static_cast<std::size_t>(gw * gh));
    for (double& g : grid) g = u(rng);
    Image im{width, height, std::vector<std::uint8_t>(static_cast<std::size_t>(width * height))};
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            const double fx = double(x) / cell, fy = double(y) / cell;
            const int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
            const double ax = fx - ix, ay = fy - iy;
            auto g = [&](int i, int j) { return grid[static_cast<std::size_t>(j * gw + i)]; };
            const double smooth = (1 - ay) * ((1 - ax) * g(ix, iy) + ax * g(ix + 1, iy)) +
                                  ay * ((1 - ax) * g(ix, iy + 1) + ax * g(ix + 1, iy + 1));
            const double v = 128 + contrast * (90 * smooth + noise * u(rng));
            im.pixels[static_cast<std::size_t>(y * width + x)] =
                static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
        }
    return im;
}

// The image moved by (dx, dy) whole pixels (what was at x is now at x + dx), the border repeated.
Image shifted(const Image& im, int dx, int dy) {
    Image out = im;
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x)
            out.pixels[static_cast<std::size_t>(y * im.width + x)] = im.at(x - dx, y - dy);
    return out;
}

// ---- the dense reference: every formula written out, in double ------------------------------

// Channel k of grey value g: cos²(π d / 3) at distance d from the channel's centre, over 3/2.
double ref_code(double g, int k) {
    const double t = (Tracker::kChannels - 2) * g / 255.0 + 0.5;
    const double d = t - k;
    return std::abs(d) < 1.5 ? std::pow(std::cos(M_PI * d / 3), 2) / 1.5 : 0.0;
}

std::vector<double> ref_kernel(double sigma) {
    const int r = static_cast<int>(std::ceil(3 * sigma));
    std::vector<double> g(static_cast<std::size_t>(2 * r + 1));
    double sum = 0;
    for (int i = -r; i <= r; ++i)
        sum += g[static_cast<std::size_t>(i + r)] = std::exp(-i * i / (2 * sigma * sigma));
    for (double& v : g) v /= sum;
    return g;
}

// The field of the search area around the box with top-left corner (bx, by) (scale 1: one patch
// pixel is one frame pixel), pixel (x, y) of the search area, channel k: the 2-D Gaussian sum of
// the codes.
double ref_field(const Image& im, int bx, int by, double sigma, int x, int y, int k) {
    const auto g = ref_kernel(sigma);
    const int r = static_cast<int>(g.size() / 2);
    const int x0 = bx - Tracker::kRadius, y0 = by - Tracker::kRadius;  // the search area's corner
    double sum = 0;
    for (int j = -r; j <= r; ++j)
        for (int i = -r; i <= r; ++i)
            sum += g[static_cast<std::size_t>(i + r)] * g[static_cast<std::size_t>(j + r)] *
                   ref_code(im.at(x0 + x + i, y0 + y + j), k);
    return sum;
}

struct RefPatch {
    std::vector<double> m;  // W x H x N, unit sum per pixel
    std::vector<double> w;  // W x H, unit sum
};

RefPatch ref_model(const Image& im, int bx, int by, double sigma, Compare c, const TrackParams& p) {
    constexpr int W = Tracker::kPatchW, H = Tracker::kPatchH, N = Tracker::kChannels;
    RefPatch out{std::vector<double>(W * H * N), std::vector<double>(W * H)};
    double wsum = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            double* m = &out.m[static_cast<std::size_t>((y * W + x) * N)];
            for (int k = 0; k < N; ++k)
                m[k] = ref_field(im, bx, by, sigma, x + Tracker::kRadius, y + Tracker::kRadius, k);
            double w = 1;
            if (c == Compare::kSpread) {
                double mean = 0, var = 0;
                for (int k = 0; k < N; ++k) mean += k * m[k];
                for (int k = 0; k < N; ++k) var += (k - mean) * (k - mean) * m[k];
                w = 1 / std::max(std::sqrt(var), double(p.spread_floor));
            } else if (c == Compare::kCoherence) {
                int best = 0;
                for (int l = 1; l + 2 < N; ++l)
                    if (m[l] + m[l + 1] + m[l + 2] > m[best] + m[best + 1] + m[best + 2]) best = l;
                const double s = m[best] + m[best + 1] + m[best + 2];
                const double zr = m[best] - (m[best + 1] + m[best + 2]) / 2;
                const double zi = std::sqrt(3.0) / 2 * (m[best + 1] - m[best + 2]);
                const double kappa = std::min(1.0, 4 * (zr * zr + zi * zi) / (s * s));
                w = kappa * s + double(p.coherence_bias);
            }
            out.w[static_cast<std::size_t>(y * W + x)] = w;
            wsum += w;
        }
    for (double& w : out.w) w /= wsum;
    return out;
}

double ref_distance(const RefPatch& model, const Image& im, int bx, int by, double sigma, int dx,
                    int dy) {
    constexpr int W = Tracker::kPatchW, H = Tracker::kPatchH, N = Tracker::kChannels;
    double d = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            double l1 = 0;
            for (int k = 0; k < N; ++k)
                l1 += std::abs(model.m[static_cast<std::size_t>((y * W + x) * N + k)] -
                               ref_field(im, bx, by, sigma, x + Tracker::kRadius + dx,
                                         y + Tracker::kRadius + dy, k));
            d += model.w[static_cast<std::size_t>(y * W + x)] * l1;
        }
    return d;
}

// ---- tests ----------------------------------------------------------------------------------

TEST(DfTracker, TheFieldIsTheGaussianSumOfTheCodesAsWrittenOut) {
    const Image im = texture(80, 60, 1);
    auto t = std::make_unique<Tracker>();
    const Box box{30, 20, 16, 16};  // scale 1: the patch's pixels are the frame's
    ASSERT_EQ(t->init(im.view(), box), TrackStatus::kOk);
    double worst = 0;
    for (int s = 0; s < 2; ++s) {
        const double sigma = s == Tracker::kFine ? 1.0 : 2.0;
        for (int y = 0; y < Tracker::kSearchH; y += 3)
            for (int x = 0; x < Tracker::kSearchW; x += 3)
                for (int k = 0; k < Tracker::kChannels; ++k)
                    worst = std::max(worst, std::abs(double(t->field(s, x, y, k)) -
                                                     ref_field(im, 30, 20, sigma, x, y, k)));
    }
    EXPECT_LT(worst, 2e-6);
    // Every pixel of the field is a distribution over grey levels: non-negative, unit sum.
    for (int y = 0; y < Tracker::kSearchH; ++y)
        for (int x = 0; x < Tracker::kSearchW; ++x) {
            float sum = 0;
            for (int k = 0; k < Tracker::kChannels; ++k) sum += t->field(Tracker::kFine, x, y, k);
            ASSERT_NEAR(sum, 1.f, 1e-5f);
        }
}

TEST(DfTracker, EachComparisonIsTheWeightedL1AsWrittenOut) {
    const Image first = texture(80, 60, 2);
    const Image next = shifted(texture(80, 60, 2), 2, -1);
    for (const Compare c : {Compare::kPlain, Compare::kSpread, Compare::kCoherence}) {
        SCOPED_TRACE(to_string(c));
        TrackParams p;
        p.compare = c;
        auto t = std::make_unique<Tracker>();
        ASSERT_TRUE(t->set_params(p));
        ASSERT_EQ(t->init(first.view(), {30, 20, 16, 16}), TrackStatus::kOk);
        t->prepare(next.view(), 38, 28);
        for (int s = 0; s < 2; ++s) {
            const double sigma = s == Tracker::kFine ? 1.0 : 2.0;
            const RefPatch model = ref_model(first, 30, 20, sigma, c, p);
            for (int y = 0; y < Tracker::kPatchH; y += 5)
                for (int x = 0; x < Tracker::kPatchW; x += 5)
                    ASSERT_NEAR(t->weight(s, x, y), model.w[static_cast<std::size_t>(y * 16 + x)],
                                1e-6);
            for (const auto& [dx, dy] : {std::pair{0, 0}, {2, -1}, {-3, 4}, {6, 6}, {-6, -2}}) {
                const double want = ref_distance(model, next, 30, 20, sigma, dx, dy);
                EXPECT_NEAR(t->distance(s, dx, dy), want, 1e-5 * (1 + want)) << dx << "," << dy;
            }
            // The true shift is the nearest candidate, and there the two fields are alike.
            EXPECT_LT(t->distance(s, 2, -1), 1e-5f);
            EXPECT_GT(t->distance(s, 0, 0), 0.1f);
        }
    }
}

TEST(DfTracker, APureTranslationIsFoundExactly) {
    // At scale 1 and at 1.25 frame pixels a patch pixel, moving by whole patch pixels: a step,
    // the same step again (where the motion prediction starts the search), a turn within reach
    // of it, and a stop.
    for (const float size : {16.f, 20.f}) {
        SCOPED_TRACE(size);
        const float scale = size / 16;
        const Image im = texture(160, 120, 3);
        auto t = std::make_unique<Tracker>();
        const Box start{60, 50, size, size};
        ASSERT_EQ(t->init(im.view(), start), TrackStatus::kOk);
        int total_x = 0, total_y = 0;
        for (const auto& [px, py] : {std::pair{4, -4}, {4, -4}, {4, -4}, {4, 0}, {4, 0}, {0, 0}}) {
            total_x += static_cast<int>(float(px) * scale);  // 4 patch pixels: 4 or 5 frame pixels
            total_y += static_cast<int>(float(py) * scale);
            const Image frame = shifted(im, total_x, total_y);
            const TrackResult r = t->track(frame.view());
            ASSERT_TRUE(r.ok());
            EXPECT_FLOAT_EQ(r.box.x, start.x + float(total_x)) << total_x;
            EXPECT_FLOAT_EQ(r.box.y, start.y + float(total_y)) << total_y;
            EXPECT_LT(r.distance, 1e-4f);
            EXPECT_GT(r.evaluations, 9);
        }
    }
}

TEST(DfTracker, MotionPredictionFollowsATargetFasterThanTheSearchRadius) {
    // Speeds 4, 8, 12 and 16 pixels a frame: beyond the radius of 6 from the second frame on,
    // 4 from the prediction (the last motion, unsmoothed) every time.
    const Image im = texture(240, 80, 4);
    for (const float gain : {1.f, 0.f}) {
        SCOPED_TRACE(gain);
        TrackParams p;
        p.motion_gain = gain;
        p.motion_smoothing = 1;
        auto t = std::make_unique<Tracker>();
        ASSERT_TRUE(t->set_params(p));
        ASSERT_EQ(t->init(im.view(), {40, 30, 16, 16}), TrackStatus::kOk);
        int moved = 0, found = 0;
        for (const int speed : {4, 8, 12, 16}) {
            moved += speed;
            const TrackResult r = t->track(shifted(im, moved, 0).view());
            found += r.box.x == 40.f + float(moved) && r.box.y == 30.f;
        }
        if (gain > 0)
            EXPECT_EQ(found, 4);
        else
            EXPECT_LE(found, 1);  // without the prediction only the first step is in reach
    }
}

TEST(DfTracker, AConstantPatchHasNoPreferredShift) {
    Image flat{64, 64, std::vector<std::uint8_t>(64 * 64, 97)};
    auto t = std::make_unique<Tracker>();
    ASSERT_EQ(t->init(flat.view(), {24, 24, 16, 16}), TrackStatus::kOk);
    t->prepare(flat.view(), 32, 32);
    const float d0 = t->distance(Tracker::kFine, 0, 0);
    for (int dy = -Tracker::kRadius; dy <= Tracker::kRadius; ++dy)
        for (int dx = -Tracker::kRadius; dx <= Tracker::kRadius; ++dx)
            ASSERT_FLOAT_EQ(t->distance(Tracker::kFine, dx, dy), d0);
    const TrackResult r = t->track(flat.view());
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r.box.x, 24.f);
    EXPECT_EQ(r.box.y, 24.f);
    // No descent takes a step: the coarse start and its 8 neighbours, the grid's 8 other starts
    // (every 6 over ±6) and the first one's 3 neighbours in the area, the fine start and its 8.
    EXPECT_EQ(r.evaluations, 9 + 8 + 3 + 9);
    EXPECT_NEAR(r.coherence, 1.f, 0.05f);  // one grey level everywhere: every pixel coherent
}

TEST(DfTracker, TheUpdateWithQOneIsTheRunningMean) {
    // The target stays put while its texture changes; with q = 1 the model is the exponentially
    // weighted running mean of the fields where it was found.
    TrackParams p;
    p.q = 1;
    p.learn_rate = 0.2f;
    p.motion_gain = 0;
    auto t = std::make_unique<Tracker>();
    auto probe = std::make_unique<Tracker>();  // reads the fields where t found the target
    ASSERT_TRUE(t->set_params(p));
    ASSERT_TRUE(probe->set_params(p));
    const Image first = texture(64, 64, 10);
    const Box box{24, 24, 16, 16};
    ASSERT_EQ(t->init(first.view(), box), TrackStatus::kOk);
    ASSERT_EQ(probe->init(first.view(), box), TrackStatus::kOk);
    constexpr int W = 16, H = 16, N = 15, R = Tracker::kRadius;
    std::vector<double> mean(2 * W * H * N);
    auto at = [&](int s, int x, int y, int k) -> double& {
        return mean[static_cast<std::size_t>(((s * H + y) * W + x) * N + k)];
    };
    for (int s = 0; s < 2; ++s)
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x)
                for (int k = 0; k < N; ++k) at(s, x, y, k) = probe->field(s, x + R, y + R, k);
    for (int n = 0; n < 12; ++n) {
        const Image frame = texture(64, 64, 20 + static_cast<unsigned>(n), 0.3);  // low contrast
        const TrackResult r = t->track(frame.view());
        ASSERT_TRUE(r.ok());
        probe->prepare(frame.view(), r.box.cx(), r.box.cy());
        for (int s = 0; s < 2; ++s)
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x)
                    for (int k = 0; k < N; ++k)
                        at(s, x, y, k) =
                            0.8 * at(s, x, y, k) + 0.2 * double(probe->field(s, x + R, y + R, k));
    }
    double worst = 0;
    for (int s = 0; s < 2; ++s)
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x)
                for (int k = 0; k < N; ++k)
                    worst =
                        std::max(worst, std::abs(double(t->model(s, x, y, k)) - at(s, x, y, k)));
    EXPECT_LT(worst, 1e-5);
    EXPECT_EQ(t->updates(), 12u);
}

TEST(DfTracker, ALargeQTakesInANewAppearanceAsAMaximumWould) {
    // A flat grey target (60) is seen once as another grey (200), channels apart: after one
    // update the new grey's share of each model pixel is λ with q = 1 (the running mean) and
    // λ^(1/q) / (λ^(1/q) + (1-λ)^(1/q)) with the power update, towards 1/2 (the maximum) as q
    // grows.
    const Image dark{64, 64, std::vector<std::uint8_t>(64 * 64, 60)};
    const Image bright{64, 64, std::vector<std::uint8_t>(64 * 64, 200)};
    double last = 0;
    for (const float q : {1.f, 4.f, 8.f}) {
        SCOPED_TRACE(q);
        TrackParams p;
        p.q = q;
        p.learn_rate = 0.2f;
        auto t = std::make_unique<Tracker>();
        ASSERT_TRUE(t->set_params(p));
        ASSERT_EQ(t->init(dark.view(), {24, 24, 16, 16}), TrackStatus::kOk);
        ASSERT_TRUE(t->track(bright.view()).ok());
        const double a = std::pow(0.2, 1.0 / double(q)), b = std::pow(0.8, 1.0 / double(q));
        for (int s = 0; s < 2; ++s)
            for (int y = 0; y < 16; y += 5)
                for (int x = 0; x < 16; x += 5) {
                    // 200 codes into channels 10 .. 12, 60 into 3 .. 5.
                    const double share =
                        t->model(s, x, y, 10) + t->model(s, x, y, 11) + t->model(s, x, y, 12);
                    ASSERT_NEAR(share, a / (a + b), 1e-5);
                }
        EXPECT_GT(a / (a + b), last);
        last = a / (a + b);
    }
}

TEST(DfTracker, BadInputIsRefusedAndChangesNothing) {
    const Image im = texture(64, 64, 5);
    auto t = std::make_unique<Tracker>();
    EXPECT_EQ(t->track(im.view()).status, TrackStatus::kNotStarted);
    EXPECT_EQ(t->init({}, {10, 10, 16, 16}), TrackStatus::kBadFrame);
    EXPECT_EQ(t->init(im.view(), {10, 10, 0, 16}), TrackStatus::kBadBox);
    EXPECT_EQ(t->init(im.view(), {NAN, 10, 16, 16}), TrackStatus::kBadBox);
    EXPECT_EQ(t->init(im.view(), {64, 10, 16, 16}), TrackStatus::kBadBox);  // right of the frame
    EXPECT_FALSE(t->started());
    TrackParams bad;
    bad.learn_rate = 0;
    EXPECT_FALSE(t->set_params(bad));
    bad = {};
    bad.q = NAN;
    EXPECT_FALSE(t->set_params(bad));
    bad = {};
    bad.sigma_coarse = 3;  // wider than the margin the field is computed with
    EXPECT_FALSE(t->set_params(bad));
    EXPECT_EQ(t->params().learn_rate, TrackParams{}.learn_rate);
    ASSERT_EQ(t->init(im.view(), {10, 10, 16, 16}), TrackStatus::kOk);
    const TrackResult r = t->track({nullptr, 64, 64, 64, 1});
    EXPECT_EQ(r.status, TrackStatus::kBadFrame);
    EXPECT_EQ(r.box.x, 10.f);
    EXPECT_EQ(t->updates(), 0u);
    // A box partly outside the frame is tracked (the border repeats); its model is finite.
    ASSERT_EQ(t->init(im.view(), {-8, 56, 16, 16}), TrackStatus::kOk);
    const TrackResult edge = t->track(im.view());
    ASSERT_TRUE(edge.ok());
    EXPECT_TRUE(std::isfinite(edge.distance));
}

TEST(DfTracker, WhileTrackingParametersStayAndARefusedInitKeepsTheTrack) {
    const Image im = texture(64, 64, 6);
    auto t = std::make_unique<Tracker>();
    ASSERT_EQ(t->init(im.view(), {20, 20, 16, 16}), TrackStatus::kOk);
    TrackParams p;
    p.q = 1;
    EXPECT_FALSE(t->set_params(p));  // the model holds M^4: q stays until the next track
    EXPECT_EQ(t->params().q, 4.f);
    EXPECT_EQ(t->init(im.view(), {0, 0, 65, 16}), TrackStatus::kBadBox);  // wider than the frame
    EXPECT_EQ(t->init({}, {20, 20, 16, 16}), TrackStatus::kBadFrame);
    EXPECT_TRUE(t->started());
    const TrackResult r = t->track(shifted(im, 2, 1).view());
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r.box.x, 22.f);
    EXPECT_EQ(r.box.y, 21.f);
}

TEST(DfTracker, LumaRgbAndYuyvFramesGiveTheSameField) {
    // Grey RGB (R = G = B) and YUYV (its Y) of the same picture code as the luma frame does; a
    // pure red and a pure blue frame land at BT.601's 0.299 and 0.114 of full scale.
    const Image im = texture(48, 48, 7);
    std::vector<std::uint8_t> rgb(48 * 48 * 3), yuyv(48 * 48 * 2);
    for (std::size_t i = 0; i < im.pixels.size(); ++i) {
        rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = im.pixels[i];
        yuyv[2 * i] = im.pixels[i];
        yuyv[2 * i + 1] = 128;
    }
    auto a = std::make_unique<Tracker>(), b = std::make_unique<Tracker>(),
         c = std::make_unique<Tracker>();
    const Box box{16, 16, 16, 16};
    ASSERT_EQ(a->init(im.view(), box), TrackStatus::kOk);
    ASSERT_EQ(b->init({rgb.data(), 48, 48, 48 * 3, 3}, box), TrackStatus::kOk);
    ASSERT_EQ(c->init({yuyv.data(), 48, 48, 48 * 2, 2}, box), TrackStatus::kOk);
    double worst = 0;
    for (int y = 0; y < Tracker::kSearchH; ++y)
        for (int x = 0; x < Tracker::kSearchW; ++x)
            for (int k = 0; k < Tracker::kChannels; ++k) {
                const double f = double(a->field(Tracker::kFine, x, y, k));
                worst = std::max({worst, std::abs(f - double(b->field(Tracker::kFine, x, y, k))),
                                  std::abs(f - double(c->field(Tracker::kFine, x, y, k)))});
            }
    EXPECT_LT(worst, 1e-5);
    for (const auto& [channel, share] : {std::pair{0, 0.299}, {2, 0.114}}) {
        std::vector<std::uint8_t> flat(48 * 48 * 3, 0);
        for (std::size_t i = 0; i < 48 * 48; ++i)
            flat[3 * i + static_cast<std::size_t>(channel)] = 255;
        auto t = std::make_unique<Tracker>();
        ASSERT_EQ(t->init({flat.data(), 48, 48, 48 * 3, 3}, box), TrackStatus::kOk);
        for (int k = 0; k < Tracker::kChannels; ++k)
            EXPECT_NEAR(t->field(Tracker::kFine, 20, 20, k), ref_code(255 * share, k), 1e-5) << k;
    }
}

// A textured square growing by 4 % a frame around a fixed centre.
Image zoomed(const Image& base, double factor) {
    Image out = base;
    for (int y = 0; y < base.height; ++y)
        for (int x = 0; x < base.width; ++x) {
            const double sx = base.width / 2.0 + (x + 0.5 - base.width / 2.0) / factor - 0.5;
            const double sy = base.height / 2.0 + (y + 0.5 - base.height / 2.0) / factor - 0.5;
            const int ix = static_cast<int>(std::floor(sx)), iy = static_cast<int>(std::floor(sy));
            const double ax = sx - ix, ay = sy - iy;
            const double v = (1 - ay) * ((1 - ax) * base.at(ix, iy) + ax * base.at(ix + 1, iy)) +
                             ay * ((1 - ax) * base.at(ix, iy + 1) + ax * base.at(ix + 1, iy + 1));
            out.pixels[static_cast<std::size_t>(y * base.width + x)] =
                static_cast<std::uint8_t>(std::lround(v));
        }
    return out;
}

TEST(DfTracker, TheScaleStepFollowsAGrowingTargetAndWithoutItTheSizeStays) {
    // Without per-pixel noise: resampling averages such noise, which the field sees as another
    // appearance (with it, the enlarged box compares worse: 0.22 against 0.16 at 4 %).
    const Image base = texture(96, 96, 8, 1.0, 0);
    for (const float step : {0.04f, 0.f}) {
        SCOPED_TRACE(step);
        TrackParams p;
        p.scale_step = step;
        auto t = std::make_unique<Tracker>();
        ASSERT_TRUE(t->set_params(p));
        ASSERT_EQ(t->init(base.view(), {40, 40, 16, 16}), TrackStatus::kOk);
        double factor = 1;
        TrackResult r;
        for (int n = 0; n < 12; ++n) {
            factor *= 1.04;
            r = t->track(zoomed(base, factor).view());
            ASSERT_TRUE(r.ok());
        }
        const double want = 16 * factor;  // 25.6 px
        if (step > 0)
            EXPECT_NEAR(r.box.w, want, 0.12 * want);
        else
            EXPECT_EQ(r.box.w, 16.f);
        EXPECT_NEAR(r.box.cx(), 48.f, 1.5f);
    }
}

TEST(DfTracker, IouOfBoxes) {
    EXPECT_FLOAT_EQ(iou({0, 0, 10, 10}, {0, 0, 10, 10}), 1.f);
    EXPECT_FLOAT_EQ(iou({0, 0, 10, 10}, {5, 0, 10, 10}), 50.f / 150.f);
    EXPECT_EQ(iou({0, 0, 10, 10}, {10, 0, 10, 10}), 0.f);
    EXPECT_EQ(iou({0, 0, 0, 0}, {0, 0, 0, 0}), 0.f);
}

}  // namespace
}  // namespace solar::track::test
