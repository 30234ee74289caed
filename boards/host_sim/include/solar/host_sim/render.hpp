// The simulated camera's eye: ground materials as mipmapped textures, a composition map, and a
// pinhole renderer that filters each pixel's footprint on the ground as a lens and sensor do.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <vector>

#include "solar/host_sim/scenario.hpp"

namespace solar::host_sim {

// A tileable texture with its mipmaps: texels B, G, R, Y (BT.601 luma) packed in 32 bits, each
// side a power of two, each level the 2 x 2 box average of the one before (wrapping).
class MipTexture {
public:
    // `bgr` is resized to the nearest power of two per side (its metres per pixel follow).
    MipTexture(const cv::Mat& bgr, double m_per_px);

    // Which levels a sample of `footprint_m` metres reads: l0 and l0 + 1 blended by t (0..256).
    struct Lod {
        int l0 = 0;
        std::uint32_t t = 0;
    };
    [[nodiscard]] Lod lod(double footprint_m) const;
    [[nodiscard]] int levels() const { return static_cast<int>(levels_.size()); }
    [[nodiscard]] const cv::Mat& level(int i) const { return levels_[static_cast<std::size_t>(i)]; }
    [[nodiscard]] double m_per_px_x() const { return m_per_px_x_; }
    [[nodiscard]] double m_per_px_y() const { return m_per_px_y_; }

private:
    std::vector<cv::Mat> levels_;  // CV_8UC4
    double m_per_px_x_ = 0.004, m_per_px_y_ = 0.004;
};

// The ground of one scenario: a texture per material (road, verge, each patch) and a
// composition map at `res_m` (road coverage, the worn band beside it, patch coverage and
// which patch), itself mipmapped; plus the top-down colour map for people.
class Ground {
public:
    explicit Ground(const Scenario& sc, double res_m = 0.02);
    static constexpr int kMaxMaterials = 8;  // road, verge and up to six patch materials
    static constexpr int kCompLevels = 6;    // composition map levels below 2 cm: 4 .. 128 cm

    static constexpr int kMaxSubLines = 4;

    // Points (x_m + i dx_m, y_m + i dy_m), i = 0..n-1, each seen by a sample `footprint_m` wide.
    struct GroundLine {
        double x_m = 0, y_m = 0, dx_m = 0, dy_m = 0, footprint_m = 0;
    };
    // The colour (B, G, R, Y in 0..255) of n pixels into out[4 i .. 4 i + 3]: the road, verge
    // and patches composed as the map reads along `centre`, each material the mean of its
    // trilinear samples along the `subs` (up to kMaxSubLines lines across the pixel footprints).
    void sample_pixels(const GroundLine& centre, const GroundLine* subs, int n_subs, int n,
                       float* out) const;
    // One point: B, G, R, Y.
    void sample(double x_m, double y_m, double footprint_m, float out[4]) const;
    [[nodiscard]] std::uint8_t sample_luma(double x_m, double y_m, double footprint_m = 0) const;

    // The point-sampled map (CameraSpec::Filter::kPoint, built only for it): colour of the
    // 2 cm cell at a world point; `coarse` reads the 4x-downsampled level.
    void sample_point(double x_m, double y_m, bool coarse, std::uint8_t out_bgr[3]) const;
    [[nodiscard]] std::uint8_t sample_point_luma(double x_m, double y_m, bool coarse) const;

    // Top-down colour map at res_m (BGR), made on first use.
    [[nodiscard]] const cv::Mat& bgr() const;
    [[nodiscard]] const cv::Mat& road_mask() const { return mask_; }
    [[nodiscard]] double x0_m() const { return x0_; }
    [[nodiscard]] double y0_m() const { return y0_; }
    [[nodiscard]] double res_m() const { return res_; }
    // Map pixel of a world point (row 0 is the largest y, so north is up in images).
    [[nodiscard]] cv::Point2d to_pixel(double x_m, double y_m) const {
        return {(x_m - x0_) / res_, (y1_ - y_m) / res_};
    }

private:
    double x0_ = 0, y0_ = 0, y1_ = 0, res_ = 0.02;
    // Road coverage, worn-band strength, patch coverage (0..255) and patch's material index.
    std::vector<cv::Mat> comp_;  // CV_8UC4 levels
    cv::Mat mask_;
    std::vector<std::shared_ptr<const MipTexture>> mats_;  // 0 road, 1 verge, 2.. patches
    mutable std::once_flag bgr_once_;
    mutable cv::Mat bgr_;
    // kPoint: the baked map (colour, luma, and both 4x downsampled) and the colour outside it.
    cv::Mat point_luma_, point_bgr_coarse_, point_luma_coarse_;
    std::uint8_t verge_bgr_[3] = {60, 120, 90};
    std::uint8_t verge_luma_ = 110;
    void bake_point(const Scenario& sc, const cv::Mat& mask, const cv::Mat& band);
};

// Something upright the camera sees: a cone, a box, a person.
struct Upright {
    enum class Shape { kCone, kBox, kPerson } shape = Shape::kCone;
    double x_m = 0, y_m = 0, radius_m = 0.1, height_m = 0.3;
    std::uint8_t bgr[3] = {0, 110, 240};
};

struct LightState {
    double gain = 1.0;
    ShadowBands shadows;
};

// Pinhole camera at height h pitched down, rendering the ground plane and uprights. Each pixel
// averages up to kMaxSubRows samples along its footprint's long side (the ground foreshortens
// towards the horizon), each filtered trilinearly to the short side: no blocks near the
// camera, no aliasing far away.
class Renderer {
public:
    // `threads`: render each frame's rows on two threads where the machine has two cores (a
    // helper thread lives as long as the renderer; frames are the same either way).
    explicit Renderer(const CameraSpec& cam, bool threads = true);
    ~Renderer();
    Renderer(const Renderer&) = delete;
    Renderer& operator=(const Renderer&) = delete;
    static constexpr int kMaxSubRows = Ground::kMaxSubLines;

    [[nodiscard]] int width() const { return w_; }
    [[nodiscard]] int height() const { return h_; }
    // Image row of the horizon for the configured pitch (may be fractional or negative).
    [[nodiscard]] double horizon_row() const;
    [[nodiscard]] double focal_px() const { return f_; }

    // Renders the view from the camera at `cam` (position and heading on the ground) into
    // `out`: width*height bytes (luma) or width*height*3 (RGB), row-major, no padding.
    void render(const Ground& ground, const Pose2& cam, const std::vector<Upright>& objects,
                const LightState& light, std::uint64_t noise_seed, bool rgb,
                std::uint8_t* out) const;

    // Projects a point given in the camera's ground frame (forward, left, up relative to the
    // ground under the camera); false if behind the camera.
    bool project(double fwd_m, double left_m, double up_m, double& u, double& v) const;

private:
    int w_, h_;
    double f_, cx_, cy_, pitch_, height_m_, max_range_m_;
    double noise_sigma_;
    // One sample row of an image row: the ground at `fwd_m` ahead, `lateral_m` per pixel
    // sideways (left of pixel u: left0_m + u * -lateral_m), filtered to `footprint_m`.
    struct SubRow {
        double fwd_m = 0, left0_m = 0, lateral_m = 0, footprint_m = 0;
    };
    struct Row {
        int n = 0;  // 0: sky
        std::array<SubRow, kMaxSubRows> sub{};
        double fwd_m = 0, left0_m = 0, lateral_m = 0, footprint_m = 0;  // the pixel centres
    };
    std::vector<Row> rows_;
    mutable std::vector<float> acc_, helper_acc_;  // one image row of B, G, R, Y per thread
    int split_row_ = 0;                            // the helper renders rows [split_row_, h)
    struct Helper;
    std::unique_ptr<Helper> helper_;
    // kPoint: one ray per pixel centre.
    bool point_ = false;
    struct Ray {
        double fwd, left, dist;  // ground point in the camera ground frame; dist < 0: sky
    };
    std::vector<Ray> rays_;
    void render_point(const Ground& ground, const Pose2& cam, const LightState& light,
                      std::uint64_t noise_seed, bool rgb, std::uint8_t* out) const;
    void render_rows(const Ground& ground, const Pose2& cam, const LightState& light,
                     std::uint64_t noise_seed, bool rgb, std::uint8_t* out, int v0, int v1,
                     std::vector<float>& acc) const;
    bool ground_ray(double v, double& fwd_m, double& t) const;
};

}  // namespace solar::host_sim
