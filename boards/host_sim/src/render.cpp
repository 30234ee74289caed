// Ground textures and their mipmaps, the composition map, and camera frames rendered from them.
#include "solar/host_sim/render.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstring>
#include <thread>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

namespace solar::host_sim {
namespace {

// Integer hash to [0, 1): the source of every procedural texture (deterministic by seed).
inline double hash01(std::int64_t x, std::int64_t y, std::uint64_t seed) {
    std::uint64_t h =
        static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ULL ^
        (static_cast<std::uint64_t>(y) + 0x632BE59BD9B4E019ULL) * 0xC2B2AE3D27D4EB4FULL ^
        seed * 0x165667B19E3779F9ULL;
    h ^= h >> 31;
    h *= 0xD6E8FEB86659FD93ULL;
    h ^= h >> 32;
    return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

inline std::int64_t wrap(std::int64_t i, std::int64_t n) {
    const std::int64_t r = i % n;
    return r < 0 ? r + n : r;
}

// Value noise in [-1, 1] with smoothstep interpolation, periodic: the lattice repeats every
// (nx, ny) cells, so a tile of it wraps without a seam.
double value_noise(double x, double y, std::int64_t nx, std::int64_t ny, std::uint64_t seed) {
    const double fx = std::floor(x), fy = std::floor(y);
    const double tx = x - fx, ty = y - fy;
    const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
    const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
    const std::int64_t x0 = wrap(ix, nx), x1 = wrap(ix + 1, nx);
    const std::int64_t y0 = wrap(iy, ny), y1 = wrap(iy + 1, ny);
    const double a = hash01(x0, y0, seed), b = hash01(x1, y0, seed);
    const double c = hash01(x0, y1, seed), d = hash01(x1, y1, seed);
    return 2.0 * (a + (b - a) * sx + (c - a) * sy + (a - b - c + d) * sx * sy) - 1.0;
}

// ---- The point-sampled map (CameraSpec::Filter::kPoint): the first renderer, unchanged ----

// Value noise in [-1, 1] with bilinear smoothing, not periodic.
double value_noise_free(double x, double y, std::uint64_t seed) {
    const double fx = std::floor(x), fy = std::floor(y);
    const double tx = x - fx, ty = y - fy;
    const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
    const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
    const double a = hash01(ix, iy, seed), b = hash01(ix + 1, iy, seed);
    const double c = hash01(ix, iy + 1, seed), d = hash01(ix + 1, iy + 1, seed);
    return 2.0 * (a + (b - a) * sx + (c - a) * sy + (a - b - c + d) * sx * sy) - 1.0;
}

// A material's colour at a point (images point-sampled, textures evaluated there).
struct PointSampler {
    Material m;
    cv::Mat image;  // BGR, when the material is an image
    std::uint64_t seed;

    void bgr_at(double x, double y, double out[3]) const {
        if (!image.empty()) {
            const int px = static_cast<int>(std::floor(x / m.image_m_per_px)) % image.cols;
            const int py = static_cast<int>(std::floor(y / m.image_m_per_px)) % image.rows;
            const cv::Vec3b v =
                image.at<cv::Vec3b>((py + image.rows) % image.rows, (px + image.cols) % image.cols);
            for (int k = 0; k < 3; ++k) out[k] = v[k];
            return;
        }
        const double g = m.grain_m;
        double t = 0.5 * value_noise_free(x / (g * m.streak), y / g, seed) +
                   0.3 * value_noise_free(x / (2.7 * g * m.streak), y / (2.7 * g), seed + 1) +
                   0.2 * value_noise_free(x / (9.0 * g), y / (9.0 * g), seed + 2);
        if (m.speckle > 0) {
            const double h = hash01(static_cast<std::int64_t>(std::floor(x / 0.012)),
                                    static_cast<std::int64_t>(std::floor(y / 0.012)), seed + 3);
            if (h < m.speckle / 2)
                t -= 1.2;
            else if (h > 1 - m.speckle / 2)
                t += 1.2;
        }
        const double delta = t * m.contrast;
        out[0] = m.rgb[2] + delta;
        out[1] = m.rgb[1] + delta;
        out[2] = m.rgb[0] + delta;
    }
};

PointSampler point_sampler(const Material& m, std::uint64_t seed) {
    PointSampler s{m, {}, seed};
    if (!m.image.empty()) s.image = cv::imread(m.image, cv::IMREAD_COLOR);
    return s;
}

// ---- The camera-like ground (CameraSpec::Filter::kArea) ----

// A procedural material baked into one periodic tile (kTilePx texels at kTileResM).
constexpr int kTilePx = 1024;
constexpr double kTileResM = 0.004;

cv::Mat procedural_tile(const Material& m, std::uint64_t seed) {
    const double tile_m = kTilePx * kTileResM;
    // Each octave's lattice is fitted to a whole number of cells per tile.
    auto cells = [&](double cell_m) {
        return std::max<std::int64_t>(1, std::llround(tile_m / cell_m));
    };
    const double g = m.grain_m;
    const std::int64_t c1x = cells(g * m.streak), c1y = cells(g);
    const std::int64_t c2x = cells(2.7 * g * m.streak), c2y = cells(2.7 * g);
    const std::int64_t c3 = cells(9.0 * g), cs = cells(0.012);
    cv::Mat tile(kTilePx, kTilePx, CV_8UC3);
    cv::parallel_for_(cv::Range(0, kTilePx), [&](const cv::Range& range) {
        for (int row = range.start; row < range.end; ++row) {
            const double fy = (row + 0.5) / kTilePx;  // 0..1 across the tile
            auto* out = tile.ptr<cv::Vec3b>(row);
            for (int col = 0; col < kTilePx; ++col) {
                const double fx = (col + 0.5) / kTilePx;
                const auto d = [](std::int64_t n) { return static_cast<double>(n); };
                double t = 0.5 * value_noise(fx * d(c1x), fy * d(c1y), c1x, c1y, seed) +
                           0.3 * value_noise(fx * d(c2x), fy * d(c2y), c2x, c2y, seed + 1) +
                           0.2 * value_noise(fx * d(c3), fy * d(c3), c3, c3, seed + 2);
                if (m.speckle > 0) {
                    const double h =
                        hash01(static_cast<std::int64_t>(std::floor(fx * d(cs))),
                               static_cast<std::int64_t>(std::floor(fy * d(cs))), seed + 3);
                    if (h < m.speckle / 2)
                        t -= 1.2;
                    else if (h > 1 - m.speckle / 2)
                        t += 1.2;
                }
                const double delta = t * m.contrast;
                // rgb in the file, BGR here.
                out[col] = cv::Vec3b(cv::saturate_cast<std::uint8_t>(m.rgb[2] + delta),
                                     cv::saturate_cast<std::uint8_t>(m.rgb[1] + delta),
                                     cv::saturate_cast<std::uint8_t>(m.rgb[0] + delta));
            }
        }
    });
    return tile;
}

// Textures are costly to bake and the same material and seed give the same one: a small
// process-wide cache (a suite or a test binary builds many worlds from few materials).
std::shared_ptr<const MipTexture> texture_for(const Material& m, std::uint64_t seed) {
    static std::mutex mutex;
    static std::map<std::string, std::shared_ptr<const MipTexture>> cache;
    const std::string key = m.image.empty()
                                ? cv::format("p %.9g %.9g %.9g %.9g %.9g %.9g %.9g %llu", m.rgb[0],
                                             m.rgb[1], m.rgb[2], m.contrast, m.grain_m, m.streak,
                                             m.speckle, static_cast<unsigned long long>(seed))
                                : cv::format("i %s %.9g", m.image.c_str(), m.image_m_per_px);
    {
        const std::lock_guard lock(mutex);
        if (const auto it = cache.find(key); it != cache.end()) return it->second;
    }
    std::shared_ptr<const MipTexture> t;
    if (!m.image.empty()) {
        cv::Mat img = cv::imread(m.image, cv::IMREAD_COLOR);
        if (img.empty()) {  // the loader checked the file exists; it may still not decode
            img = cv::Mat(1, 1, CV_8UC3, cv::Scalar(m.rgb[2], m.rgb[1], m.rgb[0]));
        }
        t = std::make_shared<const MipTexture>(img, m.image_m_per_px);
    } else {
        t = std::make_shared<const MipTexture>(procedural_tile(m, seed), kTileResM);
    }
    const std::lock_guard lock(mutex);
    if (cache.size() >= 48) cache.clear();
    cache.emplace(key, t);
    return t;
}

int nearest_power_of_two(int n) {
    int p = 1;
    while (p * 2 <= n) p *= 2;
    return (p * 2 - n < n - p) ? p * 2 : p;  // the nearer of p and 2p
}

// B, G, R and Y of a BGR image, as CV_8UC4.
cv::Mat with_luma(const cv::Mat& bgr) {
    cv::Mat y, out;
    cv::cvtColor(bgr, y, cv::COLOR_BGR2GRAY);
    std::vector<cv::Mat> planes;
    cv::split(bgr, planes);
    planes.push_back(y);
    cv::merge(planes, out);
    return out;
}

// A level's texels as a flat array (no cv::Mat look-ups in the inner loop).
struct Texels {
    const std::uint8_t* data = nullptr;
    std::size_t stride = 0;
    int cols = 1, rows = 1;
    explicit Texels(const cv::Mat& m)
        : data(m.data), stride(m.step[0]), cols(m.cols), rows(m.rows) {}
    Texels() = default;
    [[nodiscard]] std::uint32_t at(int x, int y) const {
        std::uint32_t v = 0;
        std::memcpy(
            &v, data + static_cast<std::size_t>(y) * stride + 4 * static_cast<std::size_t>(x), 4);
        return v;
    }
};

// Four floats in one SSE (or NEON) register: a texel's B, G, R, Y.
using V4 = float __attribute__((vector_size(16)));
using V4u8 = std::uint8_t __attribute__((vector_size(4)));

// A texel's four bytes as four floats.
[[gnu::always_inline]] inline V4 texel4(const Texels& m, int x, int y) {
    const std::uint8_t* p = m.data + static_cast<std::size_t>(y) * m.stride;
    std::int32_t b = 0;
    std::memcpy(&b, p + 4 * static_cast<std::size_t>(x), 4);
#if defined(__SSE2__)
    // Four bytes to four floats in four instructions (the generic conversion is scalar).
    const __m128i zero = _mm_setzero_si128();
    const __m128i w = _mm_unpacklo_epi16(_mm_unpacklo_epi8(_mm_cvtsi32_si128(b), zero), zero);
    return static_cast<V4>(_mm_cvtepi32_ps(w));
#else
    V4u8 v;
    std::memcpy(&v, &b, 4);
    return __builtin_convertvector(v, V4);
#endif
}

// Bilinear sample of a level at 16.16 fixed-point texel coordinates (texel centres at i + 0.5).
// Wrap: a tile with power-of-two sides; else clamped to the edge, or (Clamp false) the caller
// knows every texel read is inside.
template <bool Wrap, bool Clamp = !Wrap>
[[gnu::always_inline]] inline V4 bilinear(const Texels& m, std::int64_t x, std::int64_t y) {
    x -= 0x8000, y -= 0x8000;
    const float fx = static_cast<float>(x & 0xFFFF) * (1.f / 65536.f);
    const float fy = static_cast<float>(y & 0xFFFF) * (1.f / 65536.f);
    auto ix = static_cast<int>(x >> 16), iy = static_cast<int>(y >> 16);
    int ix1 = 0, iy1 = 0;
    if constexpr (Wrap) {
        const int mx = m.cols - 1, my = m.rows - 1;
        ix &= mx, iy &= my;
        ix1 = (ix + 1) & mx, iy1 = (iy + 1) & my;
    } else if constexpr (Clamp) {
        ix1 = std::clamp(ix + 1, 0, m.cols - 1), iy1 = std::clamp(iy + 1, 0, m.rows - 1);
        ix = std::clamp(ix, 0, m.cols - 1), iy = std::clamp(iy, 0, m.rows - 1);
    } else {
        ix1 = ix + 1, iy1 = iy + 1;
    }
    const V4 a = texel4(m, ix, iy), b = texel4(m, ix1, iy);
    const V4 c = texel4(m, ix, iy1), d = texel4(m, ix1, iy1);
    const V4 top = a + (b - a) * fx;
    const V4 bottom = c + (d - c) * fx;
    return top + (bottom - top) * fy;
}

constexpr double kFixed = 65536.0;  // 16.16 fixed point

inline std::int64_t fixed(double v) {
    return static_cast<std::int64_t>(std::llround(v * kFixed));
}

MipTexture::Lod lod_of(double texels, int levels) {
    const double l = std::log2(std::max(1.0, texels));
    MipTexture::Lod lod;
    lod.l0 = static_cast<int>(l);
    lod.t = static_cast<std::uint32_t>(std::lround((l - lod.l0) * 256));
    if (lod.t == 256) ++lod.l0, lod.t = 0;
    if (lod.l0 >= levels - 1) lod.l0 = levels - 1, lod.t = 0;
    return lod;
}

}  // namespace

MipTexture::MipTexture(const cv::Mat& bgr, double m_per_px) {
    const int w = nearest_power_of_two(bgr.cols), h = nearest_power_of_two(bgr.rows);
    cv::Mat base = bgr;
    if (w != bgr.cols || h != bgr.rows)
        cv::resize(bgr, base, {w, h}, 0, 0, w < bgr.cols ? cv::INTER_AREA : cv::INTER_CUBIC);
    m_per_px_x_ = m_per_px * bgr.cols / w;
    m_per_px_y_ = m_per_px * bgr.rows / h;
    levels_.push_back(with_luma(base));
    // Each level the 2 x 2 average of the one before (exact for power-of-two sides, wrapping).
    while (levels_.back().cols > 1 && levels_.back().rows > 1) {
        cv::Mat next;
        const cv::Mat& prev = levels_.back();
        cv::resize(prev, next, {prev.cols / 2, prev.rows / 2}, 0, 0, cv::INTER_AREA);
        levels_.push_back(next);
    }
}

MipTexture::Lod MipTexture::lod(double footprint_m) const {
    Lod l = lod_of(footprint_m / std::sqrt(m_per_px_x_ * m_per_px_y_), levels());
    // Blend two levels only where both weigh at least 15 %: 7 % fewer instructions per frame,
    // 0.1-0.3 dB less PSNR against OpenCV's area-averaged warp (test_render_photo).
    if (l.t < 38) {
        l.t = 0;
    } else if (l.t > 218 && l.l0 + 1 < levels()) {
        ++l.l0;
        l.t = 0;
    }
    return l;
}

Ground::Ground(const Scenario& sc, double res_m) : res_(res_m) {
    double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
    auto grow = [&](double x, double y) {
        xmin = std::min(xmin, x), xmax = std::max(xmax, x);
        ymin = std::min(ymin, y), ymax = std::max(ymax, y);
    };
    for (const Road& r : sc.roads.roads)
        for (const RoadSample& p : r.samples) grow(p.x_m, p.y_m);
    for (const Obstacle& o : sc.obstacles) grow(o.x_m, o.y_m);
    if (sc.person)
        for (const auto& p : sc.person->path) grow(p[0], p[1]);
    const double margin = 8.0;
    x0_ = xmin - margin, y0_ = ymin - margin, y1_ = ymax + margin;
    int cols = static_cast<int>(std::ceil((xmax + margin - x0_) / res_));
    int rows = static_cast<int>(std::ceil((y1_ - y0_) / res_));
    const bool point = sc.camera.filter == CameraSpec::Filter::kPoint;
    if (!point) {
        // Sides a multiple of 2^kCompLevels: each level of the composition map exactly half the
        // one before, so one scale maps world to every level (the extra cells are verge).
        constexpr int kAlign = 1 << kCompLevels;
        cols = (cols + kAlign - 1) / kAlign * kAlign;
        rows = (rows + kAlign - 1) / kAlign * kAlign;
    }

    // Road mask, anti-aliased; each road at its own width.
    mask_ = cv::Mat::zeros(rows, cols, CV_8UC1);
    for (const Road& r : sc.roads.roads) {
        std::vector<cv::Point> pts;
        const int shift = 4;
        for (const RoadSample& p : r.samples) {
            const cv::Point2d px = to_pixel(p.x_m, p.y_m);
            // OpenCV draws with pixel centres at integers; map cell i covers [i, i + 1) (the
            // point-sampled map keeps its first, half a cell off, drawing).
            if (point)
                pts.emplace_back(static_cast<int>(px.x * 16), static_cast<int>(px.y * 16));
            else
                pts.emplace_back(static_cast<int>(std::lround((px.x - 0.5) * 16)),
                                 static_cast<int>(std::lround((px.y - 0.5) * 16)));
        }
        const int thickness = std::max(1, static_cast<int>(std::lround(r.width_m / res_)));
        cv::polylines(mask_, pts, false, cv::Scalar(255), thickness, cv::LINE_AA, shift);
    }
    if (sc.open_area) mask_.setTo(0);
    // The worn edge: a band just outside the road, a little darker than the verge.
    cv::Mat band;
    cv::dilate(mask_, band, cv::getStructuringElement(cv::MORPH_ELLIPSE, {9, 9}));
    cv::GaussianBlur(band, band, {7, 7}, 0);
    if (point) bake_point(sc, mask_, band);

    // Patches: coverage of each map cell by its rectangle (anti-aliased); a later patch wins.
    cv::Mat patch_cover = cv::Mat::zeros(rows, cols, CV_8UC1);
    cv::Mat patch_id = cv::Mat::zeros(rows, cols, CV_8UC1);
    mats_.push_back(texture_for(sc.road_material, sc.seed * 7 + 1));
    mats_.push_back(texture_for(sc.verge_material, sc.seed * 7 + 2));
    for (std::size_t i = 0; i < sc.patches.size() && mats_.size() < kMaxMaterials; ++i) {
        const Patch& p = sc.patches[i];
        mats_.push_back(texture_for(p.material, sc.seed * 7 + 3));
        const cv::Point2d a = to_pixel(p.x_m - p.w_m / 2, p.y_m + p.h_m / 2);  // top left
        const cv::Point2d b = to_pixel(p.x_m + p.w_m / 2, p.y_m - p.h_m / 2);
        const int c0 = std::max(0, static_cast<int>(std::floor(a.x))),
                  c1 = std::min(cols - 1, static_cast<int>(std::ceil(b.x)));
        const int r0 = std::max(0, static_cast<int>(std::floor(a.y))),
                  r1 = std::min(rows - 1, static_cast<int>(std::ceil(b.y)));
        for (int r = r0; r <= r1; ++r)
            for (int c = c0; c <= c1; ++c) {
                const double cover_x =
                    std::clamp(std::min(c + 1.0, b.x) - std::max(c + 0.0, a.x), 0.0, 1.0);
                const double cover_y =
                    std::clamp(std::min(r + 1.0, b.y) - std::max(r + 0.0, a.y), 0.0, 1.0);
                const double cover = cover_x * cover_y;
                if (cover <= 0) continue;
                patch_cover.at<std::uint8_t>(r, c) = cv::saturate_cast<std::uint8_t>(cover * 255);
                patch_id.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(mats_.size() - 1);
            }
    }
    cv::Mat comp;
    cv::merge(std::vector<cv::Mat>{mask_, band, patch_cover, patch_id}, comp);
    comp_.push_back(comp);
    // Exact halvings only (the point-sampled map, not aligned, keeps level 0 alone).
    while (comp_.back().cols % 2 == 0 && comp_.back().rows % 2 == 0 &&
           static_cast<int>(comp_.size()) <= kCompLevels) {
        const cv::Mat& prev = comp_.back();
        const cv::Size half{prev.cols / 2, prev.rows / 2};
        cv::Mat next, ids;
        cv::resize(prev, next, half, 0, 0, cv::INTER_AREA);
        cv::resize(prev, ids, half, 0, 0, cv::INTER_NEAREST);  // an index is not averaged
        cv::mixChannels(ids, next, {3, 3});
        comp_.push_back(next);
    }
}

void Ground::bake_point(const Scenario& sc, const cv::Mat& mask, const cv::Mat& band) {
    const int rows = mask.rows, cols = mask.cols;
    const PointSampler road = point_sampler(sc.road_material, sc.seed * 7 + 1);
    const PointSampler verge = point_sampler(sc.verge_material, sc.seed * 7 + 2);
    std::vector<std::pair<cv::Rect2d, PointSampler>> patches;
    for (const Patch& p : sc.patches)
        patches.emplace_back(cv::Rect2d(p.x_m - p.w_m / 2, p.y_m - p.h_m / 2, p.w_m, p.h_m),
                             point_sampler(p.material, sc.seed * 7 + 3));
    bgr_.create(rows, cols, CV_8UC3);
    cv::parallel_for_(cv::Range(0, rows), [&](const cv::Range& range) {
        for (int row = range.start; row < range.end; ++row) {
            const double y = y1_ - (row + 0.5) * res_;
            auto* out = bgr_.ptr<cv::Vec3b>(row);
            const auto* m = mask.ptr<std::uint8_t>(row);
            const auto* b = band.ptr<std::uint8_t>(row);
            for (int col = 0; col < cols; ++col) {
                const double x = x0_ + (col + 0.5) * res_;
                double vc[3], rc[3];
                const PointSampler* vs = &verge;
                for (const auto& [rect, ps] : patches)
                    if (rect.contains({x, y})) vs = &ps;
                vs->bgr_at(x, y, vc);
                const double a = m[col] / 255.0;
                const double worn = 1.0 - 0.18 * (b[col] / 255.0) * (1 - a);
                if (a > 0) road.bgr_at(x, y, rc);
                for (int k = 0; k < 3; ++k) {
                    const double v = a > 0 ? a * rc[k] + (1 - a) * vc[k] * worn : vc[k] * worn;
                    out[col][k] = cv::saturate_cast<std::uint8_t>(v);
                }
            }
        }
    });
    cv::cvtColor(bgr_, point_luma_, cv::COLOR_BGR2GRAY);
    cv::resize(bgr_, point_bgr_coarse_, {cols / 4, rows / 4}, 0, 0, cv::INTER_AREA);
    cv::cvtColor(point_bgr_coarse_, point_luma_coarse_, cv::COLOR_BGR2GRAY);
    const cv::Scalar mean = cv::mean(bgr_);
    for (int k = 0; k < 3; ++k) verge_bgr_[k] = cv::saturate_cast<std::uint8_t>(mean[k]);
    verge_luma_ = cv::saturate_cast<std::uint8_t>(cv::mean(point_luma_)[0]);
}

void Ground::sample_point(double x, double y, bool coarse, std::uint8_t out[3]) const {
    const cv::Mat& m = coarse ? point_bgr_coarse_ : bgr_;
    const double r = coarse ? res_ * 4 : res_;
    const int col = static_cast<int>((x - x0_) / r), row = static_cast<int>((y1_ - y) / r);
    if (col < 0 || row < 0 || col >= m.cols || row >= m.rows) {
        out[0] = verge_bgr_[0], out[1] = verge_bgr_[1], out[2] = verge_bgr_[2];
        return;
    }
    const cv::Vec3b v = m.at<cv::Vec3b>(row, col);
    out[0] = v[0], out[1] = v[1], out[2] = v[2];
}

std::uint8_t Ground::sample_point_luma(double x, double y, bool coarse) const {
    const cv::Mat& m = coarse ? point_luma_coarse_ : point_luma_;
    const double r = coarse ? res_ * 4 : res_;
    const int col = static_cast<int>((x - x0_) / r), row = static_cast<int>((y1_ - y) / r);
    if (col < 0 || row < 0 || col >= m.cols || row >= m.rows) return verge_luma_;
    return m.at<std::uint8_t>(row, col);
}

namespace {

// One material's two mip levels along a line, in 16.16 texel coordinates of level l0 (level
// l0 + 1 is half of them).
struct MatLine {
    Texels l0, l1;
    float t = 0;  // weight of l1
    std::int64_t x = 0, dx = 0, y = 0, dy = 0;
    [[nodiscard, gnu::always_inline]] V4 at(int i) const {
        const std::int64_t px = x + i * dx, py = y + i * dy;
        const V4 a = bilinear<true>(l0, px, py);
        if (t == 0) return a;
        return a + (bilinear<true>(l1, px >> 1, py >> 1) - a) * t;
    }
};

}  // namespace

void Ground::sample_pixels(const GroundLine& centre, const GroundLine* subs, int n_subs, int n,
                           float* out) const {
    // The composition map, read once per pixel along the centre line: bilinear on its nearest
    // level (it is smooth at its 2 cm cells).
    const MipTexture::Lod cl = lod_of(centre.footprint_m / res_, static_cast<int>(comp_.size()));
    const int level = std::min(cl.l0 + (cl.t >= 128 ? 1 : 0), static_cast<int>(comp_.size()) - 1);
    const Texels cm(comp_[static_cast<std::size_t>(level)]);
    const double cs = std::ldexp(1.0, -level) / res_;
    const std::int64_t cx = fixed((centre.x_m - x0_) * cs), cdx = fixed(centre.dx_m * cs);
    const std::int64_t cy = fixed((y1_ - centre.y_m) * cs), cdy = fixed(-centre.dy_m * cs);
    // Both ends two cells inside the map: so is every sample between (no clamping needed).
    const auto in_map = [&](std::int64_t x, std::int64_t y) {
        return x >= 2 * 0x10000 && y >= 2 * 0x10000 &&
               x < static_cast<std::int64_t>(cm.cols - 2) * 0x10000 &&
               y < static_cast<std::int64_t>(cm.rows - 2) * 0x10000;
    };
    const bool inside = in_map(cx, cy) && in_map(cx + (n - 1) * cdx, cy + (n - 1) * cdy);
    // Every material along every sub-line, each filtered to its sub-line's footprint.
    n_subs = std::clamp(n_subs, 1, kMaxSubLines);
    std::array<std::array<MatLine, kMaxMaterials>, kMaxSubLines> ml{};
    for (int j = 0; j < n_subs; ++j) {
        const GroundLine& g = subs[j];
        for (std::size_t k = 0; k < mats_.size(); ++k) {
            MatLine& m = ml[static_cast<std::size_t>(j)][k];
            const MipTexture& tex = *mats_[k];
            const MipTexture::Lod lod = tex.lod(g.footprint_m);
            m.l0 = Texels(tex.level(lod.l0));
            m.l1 = Texels(tex.level(std::min(lod.l0 + 1, tex.levels() - 1)));
            m.t = static_cast<float>(lod.t) / 256.f;
            const double sx = std::ldexp(1.0, -lod.l0) / tex.m_per_px_x();
            const double sy = std::ldexp(1.0, -lod.l0) / tex.m_per_px_y();
            m.x = fixed(g.x_m * sx), m.dx = fixed(g.dx_m * sx);
            m.y = fixed(g.y_m * sy), m.dy = fixed(g.dy_m * sy);
        }
    }
    // A material's colour at pixel i: the mean over the sub-lines.
    const float inv_subs = 1.f / static_cast<float>(n_subs);
    const auto material = [&](std::size_t k, int i) {
        V4 c = ml[0][k].at(i);
        for (int j = 1; j < n_subs; ++j) c += ml[static_cast<std::size_t>(j)][k].at(i);
        return c * inv_subs;
    };
    for (int i = 0; i < n; ++i) {
        const std::int64_t px = cx + i * cdx, py = cy + i * cdy;
        const V4 c = inside ? bilinear<false, false>(cm, px, py) : bilinear<false>(cm, px, py);
        // Road coverage, worn band and patch coverage, 0..1.
        const float road = c[0] * (1.f / 255.f), band = c[1] * (1.f / 255.f),
                    patch = c[2] * (1.f / 255.f);
        V4 col;
        if (road >= 0.999f) {
            col = material(0, i);
        } else {
            col = material(1, i);
            if (patch > 0.f) {
                // Which patch: the nearest map cell's index (an index is not interpolated).
                const int ix = std::clamp(static_cast<int>(px >> 16), 0, cm.cols - 1);
                const int iy = std::clamp(static_cast<int>(py >> 16), 0, cm.rows - 1);
                const std::uint32_t id = cm.at(ix, iy) >> 24;
                if (id >= 2 && id < mats_.size()) col += (material(id, i) - col) * patch;
            }
            col *= 1.f - 0.18f * band * (1.f - road);  // the worn edge
            if (road > 0.f) col += (material(0, i) - col) * road;
        }
        std::memcpy(out + 4 * i, &col, sizeof col);
    }
}

void Ground::sample(double x_m, double y_m, double footprint_m, float out[4]) const {
    const GroundLine g{x_m, y_m, 0, 0, footprint_m};
    sample_pixels(g, &g, 1, 1, out);
}

std::uint8_t Ground::sample_luma(double x_m, double y_m, double footprint_m) const {
    float c[4];
    sample(x_m, y_m, footprint_m, c);
    return cv::saturate_cast<std::uint8_t>(c[3]);
}

const cv::Mat& Ground::bgr() const {
    std::call_once(bgr_once_, [this] {
        if (!bgr_.empty()) return;  // the point-sampled map is its own picture
        const cv::Mat& c = comp_.front();
        bgr_.create(c.rows, c.cols, CV_8UC3);
        cv::parallel_for_(cv::Range(0, c.rows), [&](const cv::Range& range) {
            std::vector<float> acc(static_cast<std::size_t>(4 * c.cols));
            for (int row = range.start; row < range.end; ++row) {
                const GroundLine g{x0_ + 0.5 * res_, y1_ - (row + 0.5) * res_, res_, 0, res_};
                sample_pixels(g, &g, 1, c.cols, acc.data());
                auto* out = bgr_.ptr<cv::Vec3b>(row);
                for (int col = 0; col < c.cols; ++col) {
                    const float* p = &acc[static_cast<std::size_t>(4 * col)];
                    out[col] = cv::Vec3b(cv::saturate_cast<std::uint8_t>(p[0]),
                                         cv::saturate_cast<std::uint8_t>(p[1]),
                                         cv::saturate_cast<std::uint8_t>(p[2]));
                }
            }
        });
    });
    return bgr_;
}

namespace {

// Sensor noise: a fixed table of standard normal deviates (a sum of three uniforms, close
// enough for sensor noise), read from a per-frame start with a per-frame odd stride.
constexpr std::size_t kNoiseTable = 1 << 16;
const std::array<float, kNoiseTable>& noise_table() {
    static const auto table = [] {
        std::array<float, kNoiseTable> t{};
        std::uint64_t s = 0x2545F4914F6CDD1DULL;
        for (float& v : t) {
            double acc = 0;
            for (int k = 0; k < 3; ++k) {
                s ^= s << 13, s ^= s >> 7, s ^= s << 17;
                acc += static_cast<double>(s >> 11) * (1.0 / 9007199254740992.0);
            }
            v = static_cast<float>((acc - 1.5) * 2.0);
        }
        return t;
    }();
    return table;
}

}  // namespace

Renderer::Renderer(const CameraSpec& cam, bool threads)
    : w_(cam.width),
      h_(cam.height),
      f_(cam.width / 2.0 / std::tan(cam.hfov_rad / 2)),
      cx_(cam.width / 2.0),
      cy_(cam.height / 2.0),
      pitch_(cam.pitch_rad),
      height_m_(cam.height_m),
      max_range_m_(cam.max_range_m),
      noise_sigma_(cam.noise_sigma) {
    if (cam.filter == CameraSpec::Filter::kPoint) {
        // One ray per pixel centre, as the first renderer.
        point_ = true;
        rays_.resize(static_cast<std::size_t>(w_ * h_));
        const double sp = std::sin(pitch_), cp = std::cos(pitch_);
        for (int v = 0; v < h_; ++v)
            for (int u = 0; u < w_; ++u) {
                const double a = (u + 0.5 - cx_) / f_, b = (v + 0.5 - cy_) / f_;
                const double d_fwd = cp - b * sp, d_left = -a, d_up = -sp - b * cp;
                Ray& r = rays_[static_cast<std::size_t>(v * w_ + u)];
                if (d_up >= -1e-9) {
                    r = {0, 0, -1};
                    continue;
                }
                const double t = height_m_ / -d_up;
                const double fwd = t * d_fwd, left = t * d_left;
                const double dist = std::hypot(fwd, left);
                r = {fwd, left, dist > max_range_m_ ? -1.0 : dist};
            }
        return;
    }
    rows_.resize(static_cast<std::size_t>(h_));
    acc_.resize(static_cast<std::size_t>(4 * w_));
    helper_acc_.resize(static_cast<std::size_t>(4 * w_));
    // Forward distance of the ground seen at image row position v (pixel edges at integers);
    // beyond the horizon or the range, the range.
    auto fwd_at = [&](double v) {
        double fwd = 0, t = 0;
        return ground_ray(v, fwd, t) ? std::min(fwd, max_range_m_) : max_range_m_;
    };
    for (int v = 0; v < h_; ++v) {
        Row& row = rows_[static_cast<std::size_t>(v)];
        double fwd = 0, t = 0;
        if (!ground_ray(v + 0.5, fwd, t)) continue;  // sky
        row.fwd_m = fwd;
        row.lateral_m = t / f_;
        row.left0_m = -(0.5 - cx_) / f_ * t;
        // The composition map is read once per pixel, at the footprint's geometric mean (the
        // longer extent would blur road edges sideways by the foreshortening, up to 8x).
        row.footprint_m =
            std::sqrt(row.lateral_m * std::max(row.lateral_m, fwd_at(v) - fwd_at(v + 1.0)));
        // Sub-rows along the footprint's long side: as many as it is longer than wide.
        const double along_m = fwd_at(v) - fwd_at(v + 1.0);
        const int n =
            std::clamp(static_cast<int>(std::lround(along_m / row.lateral_m)), 1, kMaxSubRows);
        row.n = n;
        for (int i = 0; i < n; ++i) {
            SubRow& s = row.sub[static_cast<std::size_t>(i)];
            double sf = fwd, st = t;
            ground_ray(v + (i + 0.5) / n, sf, st);
            s.fwd_m = sf;
            s.lateral_m = st / f_;
            s.left0_m = -(0.5 - cx_) / f_ * st;
            const double sub_along_m =
                fwd_at(v + static_cast<double>(i) / n) - fwd_at(v + static_cast<double>(i + 1) / n);
            // Filtered to the geometric mean of the sample's extents (its area's side): measured
            // against OpenCV's area-averaged warp, 0.5-1.3 dB better than the longer extent.
            s.footprint_m = std::sqrt(s.lateral_m * std::max(s.lateral_m, sub_along_m));
        }
    }
    // Two threads share a frame where the machine has two cores: the split balances the
    // samples (the sky costs nothing).
    split_row_ = h_;
    if (threads && std::thread::hardware_concurrency() > 1) {
        double total = 0, half = 0;
        for (const Row& r : rows_) total += 1 + r.n;
        split_row_ = 0;
        while (split_row_ < h_ &&
               half + 1 + rows_[static_cast<std::size_t>(split_row_)].n <= total / 2)
            half += 1 + rows_[static_cast<std::size_t>(split_row_++)].n;
        helper_ = std::make_unique<Helper>(*this);
    }
}

bool Renderer::ground_ray(double v, double& fwd_m, double& t) const {
    const double sp = std::sin(pitch_), cp = std::cos(pitch_);
    const double b = (v - cy_) / f_;
    const double d_fwd = cp - b * sp, d_up = -sp - b * cp;
    if (d_up >= -1e-9) return false;
    t = height_m_ / -d_up;
    fwd_m = t * d_fwd;
    return true;
}

double Renderer::horizon_row() const {
    return cy_ - f_ * std::tan(pitch_);
}

bool Renderer::project(double fwd, double left, double up, double& u, double& v) const {
    const double sp = std::sin(pitch_), cp = std::cos(pitch_);
    const double z = fwd * cp - (up - height_m_) * sp;  // along the optical axis
    if (z < 0.05) return false;
    const double x = -left;                              // right
    const double y = -fwd * sp - (up - height_m_) * cp;  // down
    u = cx_ + f_ * x / z;
    v = cy_ + f_ * y / z;
    return true;
}

// The helper thread: waits for a frame's job, renders its rows, says it is done. Created
// with the renderer; a frame costs two atomic waits and no heap.
// One output pixel with sensor noise: R, G, B from a B, G, R colour, or the luma.
template <class T, class Noise>
inline void put_pixel(std::uint8_t* o, bool rgb, const T* bgr, T luma, Noise& noise) {
    if (rgb) {
        o[0] = cv::saturate_cast<std::uint8_t>(bgr[2] + noise());
        o[1] = cv::saturate_cast<std::uint8_t>(bgr[1] + noise());
        o[2] = cv::saturate_cast<std::uint8_t>(bgr[0] + noise());
    } else {
        o[0] = cv::saturate_cast<std::uint8_t>(luma + noise());
    }
}

struct Renderer::Helper {
    std::atomic<std::uint64_t> requested{0}, done{0};
    std::atomic<bool> stop{false};
    struct Frame {  // this frame's arguments, written before `requested` moves
        const Ground* ground = nullptr;
        Pose2 cam;
        const LightState* light = nullptr;
        std::uint64_t noise_seed = 0;
        bool rgb = false;
        std::uint8_t* out = nullptr;
    } frame;
    std::thread thread;

    explicit Helper(const Renderer& r) {
        thread = std::thread([this, &r] {
            std::uint64_t seen = 0;
            for (;;) {
                requested.wait(seen);
                if (stop.load()) return;
                seen = requested.load();
                r.render_rows(*frame.ground, frame.cam, *frame.light, frame.noise_seed, frame.rgb,
                              frame.out, r.split_row_, r.h_, r.helper_acc_);
                done.store(seen);
                done.notify_one();
            }
        });
    }
    ~Helper() {
        stop.store(true);
        requested.fetch_add(1);
        requested.notify_one();
        thread.join();
    }
};

Renderer::~Renderer() = default;

void Renderer::render_rows(const Ground& ground, const Pose2& cam, const LightState& light,
                           std::uint64_t noise_seed, bool rgb, std::uint8_t* out, int v0, int v1,
                           std::vector<float>& acc) const {
    const double ch = std::cos(cam.heading_rad), sh = std::sin(cam.heading_rad);
    const ShadowBands& sb = light.shadows;
    const double bx = std::cos(sb.direction_rad), by = std::sin(sb.direction_rad);
    const auto& table = noise_table();
    // The noise of pixel channel k is table[start + k * step]: the same whichever thread.
    std::uint64_t s = noise_seed * 0x9E3779B97F4A7C15ULL + 0x1234567ULL;
    s ^= s >> 29, s *= 0xBF58476D1CE4E5B9ULL, s ^= s >> 32;
    const std::size_t noise_step = ((s >> 20) & (kNoiseTable - 1)) | 1;
    const auto sigma = static_cast<float>(noise_sigma_);
    const int channels = rgb ? 3 : 1;
    std::size_t noise_at =
        (s + static_cast<std::size_t>(v0 * w_ * channels) * noise_step) & (kNoiseTable - 1);
    auto noise = [&]() {
        noise_at = (noise_at + noise_step) & (kNoiseTable - 1);
        return table[noise_at] * sigma;
    };
    for (int v = v0; v < v1; ++v) {
        const Row& row = rows_[static_cast<std::size_t>(v)];
        // Each sub-row is a straight line on the ground: pixel u sees left0 - u * lateral.
        const auto line = [&](double fwd_m, double left0_m, double lateral_m, double footprint_m) {
            return Ground::GroundLine{cam.x_m + fwd_m * ch - left0_m * sh,
                                      cam.y_m + fwd_m * sh + left0_m * ch, lateral_m * sh,
                                      -lateral_m * ch, footprint_m};
        };
        if (row.n > 0) {
            std::array<Ground::GroundLine, kMaxSubRows> subs{};
            for (int i = 0; i < row.n; ++i) {
                const SubRow& sr = row.sub[static_cast<std::size_t>(i)];
                subs[static_cast<std::size_t>(i)] =
                    line(sr.fwd_m, sr.left0_m, sr.lateral_m, sr.footprint_m);
            }
            ground.sample_pixels(line(row.fwd_m, row.left0_m, row.lateral_m, row.footprint_m),
                                 subs.data(), row.n, w_, acc.data());
        }
        for (int u = 0; u < w_; ++u) {
            float* px = &acc[static_cast<std::size_t>(4 * u)];
            const double left = row.left0_m - u * row.lateral_m;
            const double dist = std::sqrt(row.fwd_m * row.fwd_m + left * left);
            if (row.n == 0 || dist > max_range_m_) {
                // Sky, brighter towards the top.
                const float sky =
                    190.f + 40.f * (1.f - static_cast<float>(v) / static_cast<float>(h_));
                px[0] = sky + 15, px[1] = sky, px[2] = sky - 10;
                px[3] = 0.114f * px[0] + 0.587f * px[1] + 0.299f * px[2];
            } else {
                double g = light.gain;
                if (sb.darkness > 0) {
                    const double wx = cam.x_m + row.fwd_m * ch - left * sh;
                    const double wy = cam.y_m + row.fwd_m * sh + left * ch;
                    const double p = wx * bx + wy * by;
                    if (p - sb.period_m * std::floor(p / sb.period_m) < sb.width_m)
                        g *= 1.0 - sb.darkness;
                }
                // Haze towards the far range.
                const double haze =
                    std::clamp((dist - 0.6 * max_range_m_) / (0.4 * max_range_m_), 0.0, 1.0);
                const auto keep = static_cast<float>(g * (1 - haze));
                const auto add = static_cast<float>(185 * haze);
                for (int k = 0; k < 4; ++k) px[k] = px[k] * keep + add;
            }
            put_pixel(out + static_cast<std::ptrdiff_t>((v * w_ + u) * channels), rgb, px, px[3],
                      noise);
        }
    }
}

void Renderer::render_point(const Ground& ground, const Pose2& cam, const LightState& light,
                            std::uint64_t noise_seed, bool rgb, std::uint8_t* out) const {
    const double ch = std::cos(cam.heading_rad), sh = std::sin(cam.heading_rad);
    const ShadowBands& sb = light.shadows;
    const double bx = std::cos(sb.direction_rad), by = std::sin(sb.direction_rad);
    std::uint64_t s = noise_seed * 0x9E3779B97F4A7C15ULL + 0x1234567ULL;
    auto noise = [&]() {
        // Sum of three uniforms: close enough to Gaussian for sensor noise, and cheap.
        double acc = 0;
        for (int k = 0; k < 3; ++k) {
            s ^= s << 13, s ^= s >> 7, s ^= s << 17;
            acc += static_cast<double>(s >> 11) * (1.0 / 9007199254740992.0);
        }
        return (acc - 1.5) * 2.0 * noise_sigma_;
    };
    const int channels = rgb ? 3 : 1;
    for (int v = 0; v < h_; ++v) {
        for (int u = 0; u < w_; ++u) {
            const Ray& r = rays_[static_cast<std::size_t>(v * w_ + u)];
            double px[3];
            if (r.dist < 0) {
                const double sky = 190 + 40.0 * (1.0 - static_cast<double>(v) / h_);
                px[0] = sky + 15, px[1] = sky, px[2] = sky - 10;
            } else {
                const double wx = cam.x_m + r.fwd * ch - r.left * sh;
                const double wy = cam.y_m + r.fwd * sh + r.left * ch;
                const bool coarse = r.dist > 4.0;
                double g = light.gain;
                if (sb.darkness > 0) {
                    const double p = std::fmod(wx * bx + wy * by, sb.period_m);
                    if ((p < 0 ? p + sb.period_m : p) < sb.width_m) g *= 1.0 - sb.darkness;
                }
                if (rgb) {
                    std::uint8_t c[3];
                    ground.sample_point(wx, wy, coarse, c);
                    for (int k = 0; k < 3; ++k) px[k] = c[k] * g;
                } else {
                    px[0] = ground.sample_point_luma(wx, wy, coarse) * g;
                }
                const double haze =
                    std::clamp((r.dist - 0.6 * max_range_m_) / (0.4 * max_range_m_), 0.0, 1.0);
                for (int k = 0; k < channels; ++k) px[k] = px[k] * (1 - haze) + 185 * haze;
            }
            put_pixel(out + static_cast<std::ptrdiff_t>((v * w_ + u) * channels), rgb, px, px[0],
                      noise);
        }
    }
}

void Renderer::render(const Ground& ground, const Pose2& cam, const std::vector<Upright>& objects,
                      const LightState& light, std::uint64_t noise_seed, bool rgb,
                      std::uint8_t* out) const {
    const double ch = std::cos(cam.heading_rad), sh = std::sin(cam.heading_rad);
    const int channels = rgb ? 3 : 1;
    if (point_) {
        render_point(ground, cam, light, noise_seed, rgb, out);
    } else if (helper_) {
        helper_->frame = {&ground, cam, &light, noise_seed, rgb, out};
        const std::uint64_t id = helper_->requested.fetch_add(1) + 1;
        helper_->requested.notify_one();
        render_rows(ground, cam, light, noise_seed, rgb, out, 0, split_row_, acc_);
        for (std::uint64_t d = helper_->done.load(); d != id; d = helper_->done.load())
            helper_->done.wait(d);
    } else {
        render_rows(ground, cam, light, noise_seed, rgb, out, 0, h_, acc_);
    }

    // Uprights, far to near so nearer ones cover farther ones.
    struct Item {
        const Upright* obj;
        double fwd, left;
    };
    std::array<Item, 64> items{};  // no heap per frame; more than 64 in view are not drawn
    std::size_t n_items = 0;
    for (const Upright& o : objects) {
        const double dx = o.x_m - cam.x_m, dy = o.y_m - cam.y_m;
        const double fwd = dx * ch + dy * sh, left = -dx * sh + dy * ch;
        if (fwd > 0.1 && fwd < max_range_m_ && n_items < items.size())
            items[n_items++] = {&o, fwd, left};
    }
    std::sort(items.begin(), items.begin() + static_cast<std::ptrdiff_t>(n_items),
              [](const Item& a, const Item& b) { return a.fwd > b.fwd; });
    for (std::size_t i = 0; i < n_items; ++i) {
        const Item& it = items[i];
        const Upright& o = *it.obj;
        double ub = 0, vb = 0, ut = 0, vt = 0;
        if (!project(it.fwd, it.left, 0, ub, vb) || !project(it.fwd, it.left, o.height_m, ut, vt))
            continue;
        const double half_w = f_ * o.radius_m / it.fwd;
        const int v0 = std::max(0, static_cast<int>(std::floor(vt))),
                  v1 = std::min(h_ - 1, static_cast<int>(std::ceil(vb)));
        for (int v = v0; v <= v1; ++v) {
            const double frac = vb > vt ? (vb - v) / (vb - vt) : 0;  // 0 at the base, 1 at the top
            double w = half_w;
            std::uint8_t c[3] = {o.bgr[0], o.bgr[1], o.bgr[2]};
            if (o.shape == Upright::Shape::kCone) {
                w = half_w * (1.0 - 0.85 * frac);
                if (frac > 0.45 && frac < 0.65) c[0] = c[1] = c[2] = 235;  // reflective band
            } else if (o.shape == Upright::Shape::kPerson) {
                if (frac > 0.86)
                    w = half_w * 0.45;  // head
                else if (frac < 0.47)
                    w = half_w * 0.7, c[0] = 70, c[1] = 50, c[2] = 40;  // legs
            }
            const double shade =
                (o.shape == Upright::Shape::kBox && v > (vt + vb) / 2) ? 0.85 : 1.0;
            const int u0 = std::max(0, static_cast<int>(std::floor(ub - w))),
                      u1 = std::min(w_ - 1, static_cast<int>(std::ceil(ub + w)));
            for (int u = u0; u <= u1; ++u) {
                std::uint8_t* o8 = out + static_cast<std::ptrdiff_t>((v * w_ + u) * channels);
                if (rgb) {
                    o8[0] = cv::saturate_cast<std::uint8_t>(c[2] * light.gain * shade);
                    o8[1] = cv::saturate_cast<std::uint8_t>(c[1] * light.gain * shade);
                    o8[2] = cv::saturate_cast<std::uint8_t>(c[0] * light.gain * shade);
                } else {
                    o8[0] = cv::saturate_cast<std::uint8_t>(
                        (0.114 * c[0] + 0.587 * c[1] + 0.299 * c[2]) * light.gain * shade);
                }
            }
        }
    }
}

}  // namespace solar::host_sim
