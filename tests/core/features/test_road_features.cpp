// Road features: area downsampling against an independent reference (and OpenCV's INTER_AREA
// where OpenCV is built), luma from RGB, the sparse code and the thumbnail.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <random>
#include <span>
#include <vector>

#include "solar/features/road_features.hpp"

#ifdef SOLAR_TEST_OPENCV
#include <opencv2/imgproc.hpp>
#endif

namespace {

using solar::features::ImageView;

// Cell means by integrating the overlap of every pixel with every cell (no spans).
std::vector<double> reference(const std::vector<std::uint8_t>& img, int w, int h, int top, int cw,
                              int ch) {
    std::vector<double> out(static_cast<std::size_t>(cw * ch), 0.0);
    const double sx = static_cast<double>(w) / cw, sy = static_cast<double>(h - top) / ch;
    for (int cy = 0; cy < ch; ++cy)
        for (int cx = 0; cx < cw; ++cx) {
            double sum = 0;
            for (int y = 0; y < h - top; ++y)
                for (int x = 0; x < w; ++x) {
                    const double ox = std::max(
                        0.0, std::min(x + 1.0, (cx + 1) * sx) - std::max(x + 0.0, cx * sx));
                    const double oy = std::max(
                        0.0, std::min(y + 1.0, (cy + 1) * sy) - std::max(y + 0.0, cy * sy));
                    sum += ox * oy * img[static_cast<std::size_t>((y + top) * w + x)];
                }
            out[static_cast<std::size_t>(cy * cw + cx)] = sum / (sx * sy);
        }
    return out;
}

std::vector<std::uint8_t> noise_image(int w, int h, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> d(0, 255);
    std::vector<std::uint8_t> img(static_cast<std::size_t>(w * h));
    for (auto& p : img) p = static_cast<std::uint8_t>(d(rng));
    return img;
}

TEST(AreaDownsample, MatchesOverlapIntegrationForFractionalRatios) {
    const int w = 160, h = 120, top = 57;  // 63 rows into 16: 3.94 rows per cell
    const auto img = noise_image(w, h, 3);
    solar::features::Grid<32, 16> grid{};
    ASSERT_TRUE((solar::features::area_downsample<32, 16>({img.data(), w, h, w, 1}, top, grid)));
    const auto ref = reference(img, w, h, top, 32, 16);
    for (std::size_t i = 0; i < grid.size(); ++i) EXPECT_NEAR(grid[i], ref[i], 1e-3) << i;
}

// Both ways of summing (given a scratch row, a band of rows first; without, every cell's span of
// every row on its own) give the overlap integral's means, channel by channel, and for bytes the
// same means.
TEST(AreaDownsample, BandsAndCellsGiveTheOverlapIntegralsMeans) {
    for (const int w : {98, 160, 173, 320}) {
        const int h = 96, top = 37;
        const auto img = noise_image(w * 3, h, static_cast<unsigned>(w));
        const ImageView view{img.data(), w, h, w * 3, 3};
        std::vector<float> band(static_cast<std::size_t>(w * 3));
        solar::features::Grid<32, 16> r{}, g{}, b{}, cr{}, cg{}, cb{};
        ASSERT_TRUE(
            (solar::features::area_downsample_rgb<32, 16, float>(view, top, r, g, b, band)));
        ASSERT_TRUE((solar::features::area_downsample_rgb<32, 16, float>(view, top, cr, cg, cb)));
        const std::array<const solar::features::Grid<32, 16>*, 3> banded{&r, &g, &b},
            celled{&cr, &cg, &cb};
        for (std::size_t c = 0; c < 3; ++c) {
            std::vector<std::uint8_t> plane(static_cast<std::size_t>(w * h));
            for (std::size_t i = 0; i < plane.size(); ++i) plane[i] = img[3 * i + c];
            const auto ref = reference(plane, w, h, top, 32, 16);
            for (std::size_t k = 0; k < ref.size(); ++k) {
                EXPECT_NEAR((*banded[c])[k], ref[k], 1e-3) << w << " " << c << " " << k;
                EXPECT_EQ((*banded[c])[k], (*celled[c])[k]) << w << " " << c << " " << k;
            }
        }
        // Grey the same way, and a scratch row too short for the frame sums per cell.
        solar::features::Grid<32, 16> grey{}, grey_cells{}, grey_short{};
        const ImageView luma{img.data(), w, h, w, 1};
        ASSERT_TRUE((solar::features::area_downsample<32, 16, float>(luma, top, grey, band)));
        ASSERT_TRUE((solar::features::area_downsample<32, 16, float>(luma, top, grey_cells)));
        ASSERT_TRUE((solar::features::area_downsample<32, 16, float>(
            luma, top, grey_short, std::span<float>(band).first(static_cast<std::size_t>(w - 1)))));
        const auto ref = reference(img, w, h, top, 32, 16);  // rows of w bytes: stride w
        for (std::size_t k = 0; k < ref.size(); ++k) {
            EXPECT_NEAR(grey[k], ref[k], 1e-3) << w << " " << k;
            EXPECT_EQ(grey[k], grey_cells[k]) << w << " " << k;
            EXPECT_EQ(grey_short[k], grey_cells[k]) << w << " " << k;
        }
    }
}

TEST(AreaDownsample, UniformStaysUniformAndStrideIsHonoured) {
    const int w = 50, h = 30, stride = 64;
    std::vector<std::uint8_t> img(static_cast<std::size_t>(stride * h), 0);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) img[static_cast<std::size_t>(y * stride + x)] = 77;
    solar::features::Grid<8, 4> grid{};
    ASSERT_TRUE((solar::features::area_downsample<8, 4>({img.data(), w, h, stride, 1}, 3, grid)));
    for (const float v : grid) EXPECT_NEAR(v, 77.f, 1e-3);
}

TEST(AreaDownsample, RgbIsConvertedToLuma) {
    const int w = 16, h = 8;
    std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w * h * 3));
    for (std::size_t i = 0; i < rgb.size(); i += 3) rgb[i] = 200, rgb[i + 1] = 100, rgb[i + 2] = 50;
    solar::features::Grid<4, 2> grid{};
    ASSERT_TRUE((solar::features::area_downsample<4, 2>({rgb.data(), w, h, w * 3, 3}, 0, grid)));
    for (const float v : grid) EXPECT_NEAR(v, 0.299f * 200 + 0.587f * 100 + 0.114f * 50, 1e-3);
}

TEST(AreaDownsample, RefusesUnusableImages) {
    std::vector<std::uint8_t> img(100, 0);
    solar::features::Grid<8, 4> grid{};
    grid.fill(-1.f);
    EXPECT_FALSE((solar::features::area_downsample<8, 4>({nullptr, 10, 10, 10, 1}, 0, grid)));
    EXPECT_FALSE((solar::features::area_downsample<8, 4>({img.data(), 10, 10, 10, 1}, 8, grid)));
    EXPECT_FALSE((solar::features::area_downsample<8, 4>({img.data(), 5, 10, 5, 1}, 0, grid)));
    EXPECT_FALSE((solar::features::area_downsample<8, 4>({img.data(), 10, 10, 5, 1}, 0, grid)));
    EXPECT_EQ(grid[0], -1.f);
}

TEST(RoadFeatures, TwoOrThreeActiveChannelsPerCellAndThumbnailIsTheHalfGrid) {
    const int w = 160, h = 120;
    const auto img = noise_image(w, h, 9);
    solar::features::RoadFeatures<32, 16, 7> f;
    ASSERT_TRUE(f.compute({img.data(), w, h, w, 1}, 40));
    EXPECT_TRUE(f.input.valid);
    EXPECT_LE(f.input.count, 3 * 32 * 16);
    EXPECT_GE(f.input.count, 2 * 32 * 16);  // a code's far tail is left out (kCodeFloor)
    for (int e = 0; e < f.input.count; ++e) {
        const auto j = f.input.index[static_cast<std::size_t>(e)];
        EXPECT_GE(j, 0);
        EXPECT_LT(j, 32 * 16 * 7);
    }
    const auto ref = reference(img, w, h, 40, 16, 8);
    for (int i = 0; i < 16 * 8; ++i)
        EXPECT_NEAR(f.thumb(i), ref[static_cast<std::size_t>(i)] / 255.0, 1e-5) << i;
    EXPECT_EQ(f.thumb(16 * 8), 1.f);
    EXPECT_FALSE(f.compute({img.data(), w, h, w, 1}, 110));
    EXPECT_FALSE(f.input.valid);
}

// Each cell's code in the input is its value's cos² code without the far tail, in every plane
// (luma, both chromaticities, texture, contrast): the channels at or below kCodeFloor are missing,
// those up to twice it tapered, the rest exactly the code's, and every cell keeps at least two.
TEST(RoadFeatures, ACellsCodeLosesItsFarTailOnlyInEveryPlane) {
    const int w = 160, h = 120, top = 40;
    // Colour ramps across and down the view, with noise that grows to the right (texture), so
    // the cells' values sweep every plane's channels.
    std::mt19937 rng(4);
    std::vector<std::uint8_t> img(static_cast<std::size_t>(w * h * 3));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            std::uniform_int_distribution<int> noise(-x / 4, x / 4);
            const int base[3] = {40 + x, 60 + 2 * (y - top), 200 - x};
            for (int c = 0; c < 3; ++c)
                img[static_cast<std::size_t>((y * w + x) * 3 + c)] =
                    static_cast<std::uint8_t>(std::clamp(base[c] + noise(rng), 0, 255));
        }
    using F = solar::features::RoadFeatures<32, 16, 7, true, true, true, true>;
    static_assert(F::kPlanes == 5 && F::kCodeFloor == 0.05f);
    F f;
    ASSERT_TRUE(f.compute({img.data(), w, h, w * 3, 3}, top));
    ASSERT_TRUE(f.input.valid);
    std::vector<float> got(static_cast<std::size_t>(F::kInputs), 0.f);
    for (int e = 0; e < f.input.count; ++e)
        got[static_cast<std::size_t>(f.input.index[static_cast<std::size_t>(e)])] =
            f.input.value[static_cast<std::size_t>(e)];
    using Enc = solar::channels::Encoder<solar::channels::Cos2Basis,
                                         solar::channels::LinearLayout<float, 7>>;
    const auto plane = [&](int p, const F::Cells& values, const Enc& enc, float hi) {
        int dropped = 0, tapered = 0;
        for (int i = 0; i < F::kCells; ++i) {
            const auto code = enc.encode(std::min(values[static_cast<std::size_t>(i)], hi));
            const std::size_t first = static_cast<std::size_t>((p * F::kCells + i) * 7);
            int kept = 0;
            for (int k = 0; k < code.kActive; ++k) {
                const float v = code.weight[static_cast<std::size_t>(k)];
                const float g = got[first + static_cast<std::size_t>(code.index(k))];
                if (v >= 2 * F::kCodeFloor) {
                    EXPECT_NEAR(g, v, 1e-6f) << p << " " << i;
                } else if (v <= F::kCodeFloor) {
                    EXPECT_EQ(g, 0.f) << p << " " << i;
                    dropped += v > 0 ? 1 : 0;
                } else {
                    EXPECT_NEAR(g, 2 * (v - F::kCodeFloor), 1e-6f) << p << " " << i;
                    ++tapered;
                }
                kept += g > 0 ? 1 : 0;
            }
            EXPECT_GE(kept, 2) << p << " " << i;
        }
        EXPECT_GT(dropped, 0) << "plane " << p << ": no tail to leave out in this picture";
        EXPECT_GT(tapered, 0) << "plane " << p;
    };
    constexpr float kNone = 1e9f;
    plane(0, f.grid, Enc({0.f, 255.f}), kNone);
    plane(1, f.excess_green, Enc({F::kChromaLo, F::kChromaHi}), kNone);
    plane(2, f.red_blue, Enc({F::kChromaLo, F::kChromaHi}), kNone);
    plane(F::kTexturePlane, f.texture, Enc({0.f, F::kTextureHi}), F::kTextureHi);
    plane(F::kContrastPlane, f.contrast, Enc({-F::kContrastRange, F::kContrastRange}), kNone);
}

TEST(RoadFeatures, GainNormalisationMakesBrightnessIrrelevant) {
    const int w = 160, h = 120;
    auto img = noise_image(w, h, 11);
    for (auto& p : img) p = static_cast<std::uint8_t>(40 + p / 2);  // 40..167
    auto dark = img;
    for (auto& p : dark) p = static_cast<std::uint8_t>(p / 2);
    solar::features::RoadFeatures<32, 16, 7, true> a, b;
    solar::features::RoadFeatures<32, 16, 7, false> plain_a, plain_b;
    ASSERT_TRUE(a.compute({img.data(), w, h, w, 1}, 40));
    ASSERT_TRUE(b.compute({dark.data(), w, h, w, 1}, 40));
    ASSERT_TRUE(plain_a.compute({img.data(), w, h, w, 1}, 40));
    ASSERT_TRUE(plain_b.compute({dark.data(), w, h, w, 1}, 40));
    float mean = 0, worst = 0, plain_worst = 0;
    for (std::size_t i = 0; i < a.grid.size(); ++i) {
        mean += a.grid[i] / static_cast<float>(a.grid.size());
        worst = std::max(worst, std::abs(a.grid[i] - b.grid[i]));
        plain_worst = std::max(plain_worst, std::abs(plain_a.grid[i] - plain_b.grid[i]));
    }
    EXPECT_NEAR(mean, 110.f, 0.5f);
    EXPECT_LT(worst, 1.5f);  // only the 8-bit rounding of the darker image differs
    EXPECT_GT(plain_worst, 20.f);
}

TEST(RoadFeatures, ChromaTellsGrassFromGreyRoadAndIgnoresShadows) {
    // Left half grey road (R = G = B), right half grass; then a shadow halves the light on the
    // middle columns. Luma changes under the shadow, the chroma planes do not.
    const int w = 160, h = 120, top = 40;
    std::vector<std::uint8_t> lit(static_cast<std::size_t>(w * h * 3));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            std::uint8_t* p = &lit[static_cast<std::size_t>((y * w + x) * 3)];
            const bool grass = x >= w / 2;
            p[0] = grass ? 88 : 120, p[1] = grass ? 128 : 120, p[2] = grass ? 60 : 120;
        }
    auto shaded = lit;
    for (int y = 0; y < h; ++y)
        for (int x = w / 4; x < 3 * w / 4; ++x)
            for (int c = 0; c < 3; ++c) {
                std::uint8_t& v = shaded[static_cast<std::size_t>((y * w + x) * 3 + c)];
                v = static_cast<std::uint8_t>(v / 2);
            }
    using F = solar::features::RoadFeatures<32, 16, 7, false, true>;
    static_assert(F::kInputs == 3 * 32 * 16 * 7);
    F a, b;
    ASSERT_TRUE(a.compute({lit.data(), w, h, w * 3, 3}, top));
    ASSERT_TRUE(b.compute({shaded.data(), w, h, w * 3, 3}, top));
    EXPECT_NEAR(a.excess_green[0], 0.f, 1e-6);                       // road
    EXPECT_NEAR(a.excess_green[31], (256.f - 148.f) / 276.f, 1e-4);  // grass
    EXPECT_NEAR(a.red_blue[31], 28.f / 276.f, 1e-4);
    float chroma_worst = 0, luma_worst = 0;
    for (std::size_t i = 0; i < a.grid.size(); ++i) {
        chroma_worst = std::max({chroma_worst, std::abs(a.excess_green[i] - b.excess_green[i]),
                                 std::abs(a.red_blue[i] - b.red_blue[i])});
        luma_worst = std::max(luma_worst, std::abs(a.grid[i] - b.grid[i]));
    }
    EXPECT_LT(chroma_worst, 0.01f);  // 8-bit rounding of the halved values only
    EXPECT_GT(luma_worst, 40.f);
    // The thumbnail is excess green, scaled from kChromaLo..kChromaHi to 0..1.
    EXPECT_NEAR(a.thumb(0), (0.f - F::kChromaLo) / (F::kChromaHi - F::kChromaLo), 1e-5);
    EXPECT_EQ(a.thumb(F::kRegressors - 1), 1.f);
    EXPECT_LE(a.input.count, 3 * 32 * 16 * 3);  // three planes, at most 3 channels per cell each
    EXPECT_GE(a.input.count, 2 * 32 * 16 * 3);
}

TEST(RoadFeatures, ChromaFromALumaCameraSaysNothing) {
    const int w = 160, h = 120;
    const auto img = noise_image(w, h, 13);
    solar::features::RoadFeatures<32, 16, 7, false, true> f;
    ASSERT_TRUE(f.compute({img.data(), w, h, w, 1}, 40));
    for (std::size_t i = 0; i < f.grid.size(); ++i) {
        EXPECT_EQ(f.excess_green[i], 0.f);
        EXPECT_EQ(f.red_blue[i], 0.f);
    }
    // ... so the regressions' thumbnail is its luma (excess green would be the same
    // everywhere): the mean of each 2 x 2 cells, over 0..255.
    using F = solar::features::RoadFeatures<32, 16, 7, false, true>;
    for (int ty = 0; ty < F::kThumbH; ++ty)
        for (int tx = 0; tx < F::kThumbW; ++tx) {
            const auto at = [&](int x, int y) {
                return f.grid[static_cast<std::size_t>(y * 32 + x)];
            };
            const float m = (at(2 * tx, 2 * ty) + at(2 * tx + 1, 2 * ty) + at(2 * tx, 2 * ty + 1) +
                             at(2 * tx + 1, 2 * ty + 1)) /
                            4.f;
            EXPECT_NEAR(f.thumb(ty * F::kThumbW + tx), m / 255.f, 1e-5);
        }
    float lo = 1, hi = 0;
    for (int i = 0; i + 1 < F::kRegressors; ++i)
        lo = std::min(lo, f.thumb(i)), hi = std::max(hi, f.thumb(i));
    EXPECT_GT(hi - lo, 0.05f);  // it varies with the picture
}

// A V4L2 camera's YUYV frame gives the features of the same picture in RGB: grey road (Y 100,
// U = V = 128) on green grass, and the chroma planes tell them apart as they do for RGB.
TEST(RoadFeatures, YuyvFramesGiveTheFeaturesOfTheirRgbPicture) {
    using F = solar::features::RoadFeatures<8, 4, 7, true, true>;
    const int w = 64, h = 32;
    std::vector<std::uint8_t> yuyv(static_cast<std::size_t>(w * h * 2));
    std::vector<std::uint8_t> rgb(static_cast<std::size_t>(w * h * 3));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; x += 2) {
            const bool road = x >= 24 && x < 40;
            // Grass: Y 110, U 100 (less blue), V 110 (less red) -> green.
            const std::uint8_t Y = road ? 100 : 110, U = road ? 128 : 100, V = road ? 128 : 110;
            std::uint8_t* p = &yuyv[static_cast<std::size_t>((y * w + x) * 2)];
            p[0] = Y, p[1] = U, p[2] = Y, p[3] = V;
            const auto c = solar::features::rgb_from_yuv(Y, U, V);
            for (int k = 0; k < 2; ++k) {
                std::uint8_t* q = &rgb[static_cast<std::size_t>((y * w + x + k) * 3)];
                q[0] = static_cast<std::uint8_t>(std::lround(c.r));
                q[1] = static_cast<std::uint8_t>(std::lround(c.g));
                q[2] = static_cast<std::uint8_t>(std::lround(c.b));
            }
        }
    F from_yuyv, from_rgb;
    ASSERT_TRUE(from_yuyv.compute({yuyv.data(), w, h, w * 2, 2}, 0));
    ASSERT_TRUE(from_rgb.compute({rgb.data(), w, h, w * 3, 3}, 0));
    for (std::size_t i = 0; i < from_rgb.grid.size(); ++i) {
        EXPECT_NEAR(from_yuyv.grid[i], from_rgb.grid[i], 0.6f) << i;  // RGB rounded to 8 bits
        EXPECT_NEAR(from_yuyv.excess_green[i], from_rgb.excess_green[i], 0.01f) << i;
    }
    // Grass is green, the road grey.
    EXPECT_GT(from_yuyv.excess_green[0], 0.2f);
    EXPECT_NEAR(from_yuyv.excess_green[4], 0.f, 0.02f);  // cell 4 of 8 covers x 32..39: road
    // An odd width is no YUYV frame.
    EXPECT_FALSE(from_yuyv.compute({yuyv.data(), w - 1, h, w * 2, 2}, 0));
}

#ifdef SOLAR_TEST_OPENCV
// The YUV-to-RGB conversion is OpenCV's (COLOR_YUV2RGB_YUYV) to within its rounding.
TEST(RoadFeatures, YuyvConversionAgreesWithOpenCv) {
    const int w = 160, h = 120;
    std::mt19937 rng(11);
    std::uniform_int_distribution<int> byte(16, 240);
    std::vector<std::uint8_t> yuyv(static_cast<std::size_t>(w * h * 2));
    for (auto& b : yuyv) b = static_cast<std::uint8_t>(byte(rng));
    cv::Mat rgb;
    cv::cvtColor(cv::Mat(h, w, CV_8UC2, yuyv.data()), rgb, cv::COLOR_YUV2RGB_YUYV);
    int off = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const auto c =
                solar::features::yuyv_pixel(&yuyv[static_cast<std::size_t>(y * w * 2)], x);
            const cv::Vec3b o = rgb.at<cv::Vec3b>(y, x);
            const float d =
                std::max({std::abs(c.r - o[0]), std::abs(c.g - o[1]), std::abs(c.b - o[2])});
            if (d > 1.5f) ++off;
        }
    EXPECT_EQ(off, 0);
}

TEST(AreaDownsample, AgreesWithOpenCvInterArea) {
    const int w = 160, h = 120, top = 61;
    auto img = noise_image(w, h, 5);
    const cv::Mat m(h, w, CV_8UC1, img.data());
    cv::Mat small;
    cv::resize(m.rowRange(top, h), small, {32, 16}, 0, 0, cv::INTER_AREA);
    solar::features::Grid<32, 16> grid{}, banded{};
    std::vector<float> band(static_cast<std::size_t>(w));
    ASSERT_TRUE((solar::features::area_downsample<32, 16>({img.data(), w, h, w, 1}, top, grid)));
    ASSERT_TRUE((solar::features::area_downsample<32, 16, float>({img.data(), w, h, w, 1}, top,
                                                                 banded, band)));
    for (int i = 0; i < 32 * 16; ++i) {  // OpenCV rounds to 8 bits
        EXPECT_NEAR(grid[static_cast<std::size_t>(i)], small.data[i], 0.51) << i;
        EXPECT_NEAR(banded[static_cast<std::size_t>(i)], small.data[i], 0.51) << i;
    }
}
#endif

}  // namespace

// Texture energy tells a grainy road from a smooth verge of the same mean grey, and does not
// change with exposure (the mean gradient is divided by the mean level).
TEST(RoadFeatures, TextureEnergyTellsGrainFromSmoothOfTheSameGrey) {
    const int w = 160, h = 120, top = 40;
    std::vector<std::uint8_t> img(static_cast<std::size_t>(w * h));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const bool road = x < w / 2;  // left half: a checker of 90 and 150 (mean 120)
            img[static_cast<std::size_t>(y * w + x)] =
                road ? static_cast<std::uint8_t>(((x + y) % 2) ? 150 : 90) : 120;
        }
    auto dim = img;
    for (std::uint8_t& v : dim) v = static_cast<std::uint8_t>(v / 2);
    using F = solar::features::RoadFeatures<32, 16, 7, false, false, true>;
    static_assert(F::kInputs == 2 * 32 * 16 * 7 && F::kTexturePlane == 1);
    F a, b;
    ASSERT_TRUE(a.compute({img.data(), w, h, w, 1}, top));
    ASSERT_TRUE(b.compute({dim.data(), w, h, w, 1}, top));
    // Road cells: |dx| + |dy| = 120 per pixel over a mean of 120 (+ the floor of 8).
    EXPECT_NEAR(a.texture[0], 120.f / 128.f, 0.02f);
    EXPECT_NEAR(a.texture[31], 0.f, 1e-6);    // the smooth verge
    EXPECT_NEAR(a.grid[0], a.grid[31], 2.f);  // the same grey (a 5 x 5 cell of the checker)
    // Halved exposure: 60 over 60 + 8.
    EXPECT_NEAR(b.texture[0], 60.f / 68.f, 0.02f);
    EXPECT_GE(a.input.count, 2 * 32 * 16 * 2);
}

namespace {

// Cell i's code in plane `plane` as a dense Pix-vector (the input's entries in its range).
template <class F>
std::vector<float> cell_code(const F& f, int plane, int i) {
    std::vector<float> code(F::kPixelChannels, 0.f);
    const int first = (plane * F::kCells + i) * F::kPixelChannels;
    for (int e = 0; e < f.input.count; ++e) {
        const int j = f.input.index[static_cast<std::size_t>(e)];
        if (j >= first && j < first + F::kPixelChannels)
            code[static_cast<std::size_t>(j - first)] += f.input.value[static_cast<std::size_t>(e)];
    }
    return code;
}

float cosine(const std::vector<float>& a, const std::vector<float>& b) {
    float ab = 0, aa = 0, bb = 0;
    for (std::size_t k = 0; k < a.size(); ++k)
        ab += a[k] * b[k], aa += a[k] * a[k], bb += b[k] * b[k];
    return ab / std::sqrt(aa * bb);
}

}  // namespace

// A road 8 grey levels above its verge (scikit-image's gravel on its grass differ so) is a
// fraction of a channel apart in the 0..255 luma code, but most of a channel apart in the local
// contrast plane, which exposure does not change (with gain normalisation).
TEST(RoadFeatures, LocalContrastResolvesARoadAFewLevelsAboveItsVerge) {
    const int w = 160, h = 120, top = 40;
    std::vector<std::uint8_t> img(static_cast<std::size_t>(w * h));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)  // the road in the middle half of the view
            img[static_cast<std::size_t>(y * w + x)] = (x >= w / 4 && x < 3 * w / 4) ? 126 : 118;
    auto dim = img;
    for (std::uint8_t& v : dim) v = static_cast<std::uint8_t>(v / 2);
    using F = solar::features::RoadFeatures<32, 16, 7, true, false, false, true>;
    static_assert(F::kInputs == 2 * 32 * 16 * 7 && F::kContrastPlane == 1);
    F a, b;
    ASSERT_TRUE(a.compute({img.data(), w, h, w, 1}, top));
    ASSERT_TRUE(b.compute({dim.data(), w, h, w, 1}, top));
    const int verge = 0, road = 16;  // cells of the first grid row
    // Half the row is road: each side is half the difference from the row's mean (after the
    // gain normalisation to a mean of 110: 8 x 110 / 122 = 7.2 levels between them).
    EXPECT_NEAR(a.contrast[road], 3.6f, 0.1f);
    EXPECT_NEAR(a.contrast[verge], -3.6f, 0.1f);
    EXPECT_NEAR(b.contrast[road], a.contrast[road], 0.5f);  // half the light: the same
    const float luma_cos = cosine(cell_code(a, 0, road), cell_code(a, 0, verge));
    const float contrast_cos =
        cosine(cell_code(a, F::kContrastPlane, road), cell_code(a, F::kContrastPlane, verge));
    EXPECT_GT(luma_cos, 0.97f);
    EXPECT_LT(contrast_cos, 0.8f);
    // Both planes' codes of every cell: two or three channels each (a code's far tail left out).
    EXPECT_GE(a.input.count, 2 * 32 * 16 * 2);
    EXPECT_LE(a.input.count, 2 * 32 * 16 * 3);
}
