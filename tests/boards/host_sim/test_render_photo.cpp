// The camera-like renderer against OpenCV: a flat ground covered by a photograph looks like
// that photograph warped by the camera's homography and area-averaged over each pixel.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "sim_test_util.hpp"

namespace solar::host_sim::test {
namespace {

constexpr double kMPerPx = 0.004;  // the photograph at 4 mm per pixel, as the issue's gravel

struct Bands {
    double near_db = 0, mid_db = 0, far_db = 0;  // PSNR of ground 0-1 m, 1-3 m, 3-8 m ahead
};

double psnr(const cv::Mat& a, const cv::Mat& b) {
    cv::Mat d;
    cv::absdiff(a, b, d);
    d.convertTo(d, CV_64F);
    const cv::Scalar s = cv::sum(d.mul(d));
    const double mse = (s[0] + s[1] + s[2]) / static_cast<double>(a.total()) / a.channels();
    return 10 * std::log10(255.0 * 255.0 / std::max(mse, 1e-12));
}

class PhotoGround : public ::testing::Test {
protected:
    void SetUp() override {
        photo_ = "etr/pebbles04.png";
        const auto path = photos_dir() / photo_;
        ASSERT_TRUE(std::filesystem::exists(path))
            << path << ": the build fetches the photographs (target photos)";
        image_ = cv::imread(path.string(), cv::IMREAD_COLOR);
        ASSERT_FALSE(image_.empty());
    }

    // The scene: the whole ground is the photograph (open area, no road), no noise or haze.
    Scenario scene(const std::string& photo) const {
        Scenario sc =
            scenario_from(R"({"seed":1,"world":{"open_area":true,
            "verge":{"image":"photo:)" +
                          photo + R"(","image_m_per_px":)" + std::to_string(kMPerPx) + R"(},
            "roads":[{"id":"r","start":[0,0,0],"segments":[["straight",2]]}]},
            "camera":{"format":"rgb","noise_sigma":0,"max_range_m":200}})");
        return sc;
    }

    // Ground distance ahead of the camera seen at image row position v (pixel edges integer).
    static double fwd_at(const CameraSpec& c, double v) {
        const double f = c.width / 2.0 / std::tan(c.hfov_rad / 2), cy = c.height / 2.0;
        const double sp = std::sin(c.pitch_rad), cp = std::cos(c.pitch_rad);
        const double b = (v - cy) / f;
        return c.height_m * (cp - b * sp) / (sp + b * cp);
    }

    // OpenCV's picture of the same view: the photograph tiled over the ground, warped by the
    // homography from camera pixels to photograph pixels at `ss` x the camera's resolution
    // (cv::warpPerspective, INTER_AREA asked: OpenCV warps with bilinear weights), then
    // area-averaged down to the camera's pixels (cv::resize INTER_AREA): each pixel the mean
    // of its footprint, as a sensor integrates it. `ss` 1 with INTER_NEAREST is what a
    // point-sampling renderer shows.
    cv::Mat reference(const CameraSpec& c, const Pose2& cam, int top_row, int ss,
                      int interpolation) const {
        const double f = c.width / 2.0 / std::tan(c.hfov_rad / 2), cx = c.width / 2.0,
                     cy = c.height / 2.0;
        const double sp = std::sin(c.pitch_rad), cp = std::cos(c.pitch_rad), h = c.height_m;
        // Output pixel (X, Y) at ss x: camera coordinates a, b of its centre.
        const cv::Matx33d ab(1 / (ss * f), 0, (0.5 / ss - cx) / f,            //
                             0, 1 / (ss * f), (0.5 / ss + top_row - cy) / f,  //
                             0, 0, 1);
        // (a, b, 1) -> homogeneous ground point (fwd, left, w) in the camera's ground frame.
        const cv::Matx33d ground(0, -h * sp, h * cp,  //
                                 -h, 0, 0,            //
                                 0, cp, sp);
        const double ch = std::cos(cam.heading_rad), sh = std::sin(cam.heading_rad);
        const cv::Matx33d world(ch, -sh, cam.x_m,  //
                                sh, ch, cam.y_m,   //
                                0, 0, 1);
        // The tiled photograph covering every ground point in view (tile-aligned origin).
        const double tile_x = image_.cols * kMPerPx, tile_y = image_.rows * kMPerPx;
        const double reach = fwd_at(c, top_row) * 1.5 + 1;
        const double ox = std::floor((cam.x_m - reach) / tile_x) * tile_x;
        const double oy = std::floor((cam.y_m - reach) / tile_y) * tile_y;
        const int nx = static_cast<int>(std::ceil(2 * reach / tile_x)) + 1;
        const int ny = static_cast<int>(std::ceil(2 * reach / tile_y)) + 1;
        cv::Mat src;
        cv::repeat(image_, ny, nx, src);
        // World metres -> source pixel coordinates (OpenCV's pixel centres are integers; the
        // texture's texel i covers [i, i + 1) x 4 mm).
        const cv::Matx33d to_src(1 / kMPerPx, 0, -ox / kMPerPx - 0.5,  //
                                 0, 1 / kMPerPx, -oy / kMPerPx - 0.5,  //
                                 0, 0, 1);
        const cv::Matx33d m = to_src * world * ground * ab;
        cv::Mat big, out;
        cv::warpPerspective(src, big, cv::Mat(m), {c.width * ss, (c.height - top_row) * ss},
                            interpolation | cv::WARP_INVERSE_MAP);
        cv::resize(big, out, {c.width, c.height - top_row}, 0, 0, cv::INTER_AREA);
        return out;
    }

    // PSNR per distance band of `ours` (rows from top_row) against `ref`.
    Bands compare(const CameraSpec& c, const cv::Mat& ours, const cv::Mat& ref, int top_row) const {
        Bands b;
        auto band = [&](double lo_m, double hi_m) {
            int r0 = -1, r1 = -1;
            for (int v = top_row; v < c.height; ++v) {
                const double d = fwd_at(c, v + 0.5);
                if (d <= hi_m && r0 < 0) r0 = v;
                if (d >= lo_m) r1 = v;
            }
            EXPECT_GE(r1, r0);
            const cv::Range rows(r0 - top_row, r1 - top_row + 1);
            return psnr(ours.rowRange(rows), ref.rowRange(rows));
        };
        b.near_db = band(0, 1), b.mid_db = band(1, 3), b.far_db = band(3, 8);
        return b;
    }

    std::string photo_;
    cv::Mat image_;
};

TEST_F(PhotoGround, AFlatGroundLooksLikeItsPhotographAtEveryDistance) {
    const Scenario sc = scene(photo_);
    const Ground ground(sc);
    const Renderer renderer(sc.camera);
    const CameraSpec& c = sc.camera;
    int top_row = 0;  // the first row whose ground is within 8 m
    while (fwd_at(c, top_row) > 8 || fwd_at(c, top_row) < 0) ++top_row;
    for (const Pose2 cam : {Pose2{0.3, 0.2, 0.0}, Pose2{1.7, -0.4, 0.52}, Pose2{-2.1, 3.3, 2.4}}) {
        std::vector<std::uint8_t> rgb(static_cast<std::size_t>(c.width * c.height * 3));
        renderer.render(ground, cam, {}, LightState{}, 0, true, rgb.data());
        cv::Mat ours(c.height, c.width, CV_8UC3, rgb.data());
        cv::cvtColor(ours, ours, cv::COLOR_RGB2BGR);
        ours = ours.rowRange(top_row, c.height).clone();
        const cv::Mat ref = reference(c, cam, top_row, 8, cv::INTER_AREA);
        const Bands b = compare(c, ours, ref, top_row);
        // What a point-sampling renderer shows: the same warp, one sample per pixel (OpenCV's
        // INTER_NEAREST at the camera's resolution).
        const Bands point =
            compare(c, reference(c, cam, top_row, 1, cv::INTER_NEAREST), ref, top_row);
        std::printf(
            "pose (%.1f, %.1f, %.2f): PSNR near %.1f mid %.1f far %.1f dB"
            " (point sampling: %.1f %.1f %.1f)\n",
            cam.x_m, cam.y_m, cam.heading_rad, b.near_db, b.mid_db, b.far_db, point.near_db,
            point.mid_db, point.far_db);
        // Measured 37.9-38.5 / 29.3-29.6 / 26.6-27.3 dB (boards/host_sim/README.md).
        EXPECT_GE(b.near_db, 37.0);
        EXPECT_GE(b.mid_db, 28.5);
        EXPECT_GE(b.far_db, 26.0);
        EXPECT_GT(b.far_db, point.far_db + 10);  // no aliasing far away
    }
}

}  // namespace
}  // namespace solar::host_sim::test
