// The tracking benchmark's sequences (track_sequences.hpp): photographs of scikit-image
// (Debian's python3-skimage) as scenes and as the objects moving over them.
#include "track_sequences.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "progress.hpp"

namespace solar::cli {
namespace {

namespace fs = std::filesystem;
constexpr int kWidth = 320, kHeight = 240;
constexpr double kTau = 2 * std::numbers::pi;
// Paths and changes are periodic over this many frames, whatever a sequence's length, so that a
// short run (--tiny) sees the same motion per frame as the full one.
constexpr int kCycle = 150;

// The phase of frame f in its cycle, 0 .. 1.
double phase_of(int f) {
    return static_cast<double>(f % kCycle) / kCycle;
}

std::vector<SequenceInfo> specs(int frames) {
    return {
        {"baseline", "a cat's face over a motorcycle scene, moving smoothly (up to 6 px a frame)",
         frames},
        {"illumination",
         "a mission patch over a coffee table while the light changes (x 0.45 .. 1.3) and a "
         "shadow sweeps across",
         frames},
        {"occlusion",
         "a cat's face over a rocket scene; a strip of gravel passes in front of it, "
         "covering up to 54 % of it",
         frames},
        {"distractor", "an old coin crossing another coin like it (passing beneath it)", frames},
        {"shake",
         "a face over a motorcycle scene, the camera shaking (up to 12 px off its place, so "
         "jumps of up to 24 px from one frame to the next)",
         frames},
        {"appearance", "a cat's face turning slowly into a person's face and rotating by up to 15°",
         frames},
        {"fast", "a mission patch over a motorcycle scene at up to 15 px a frame", frames},
        {"low_contrast",
         "a cat's face over a grey photograph at a quarter of the contrast, noisier", frames},
    };
}

cv::Mat load(const fs::path& photos, const std::string& name, std::string& error) {
    const fs::path p = photos / "skimage" / name;
    cv::Mat m = cv::imread(p.string(), cv::IMREAD_COLOR);
    if (m.empty())
        error = fmt::format("cannot read {} (build the `photos` target, or set SOLAR_PHOTOS_DIR)",
                            p.string());
    return m;
}

cv::Mat crop(const cv::Mat& photo, cv::Rect r, cv::Size size) {
    cv::Mat out;
    cv::resize(photo(r & cv::Rect(0, 0, photo.cols, photo.rows)), out, size, 0, 0, cv::INTER_AREA);
    return out;
}

// The scene seen by the camera with its top-left corner at (x, y) of the background.
cv::Mat view(const cv::Mat& background, int x, int y) {
    x = std::clamp(x, 0, background.cols - kWidth);
    y = std::clamp(y, 0, background.rows - kHeight);
    return background(cv::Rect(x, y, kWidth, kHeight)).clone();
}

// Draws `object` with its top-left corner at (x, y) (sub-pixel, bilinear), rotated by `deg`
// about its centre; pixels that would sample outside the object are left as they were.
void paste(cv::Mat& frame, const cv::Mat& object, double x, double y, double deg = 0) {
    const cv::Point2f c(static_cast<float>(object.cols) / 2, static_cast<float>(object.rows) / 2);
    cv::Mat m = cv::getRotationMatrix2D(c, deg, 1.0);
    m.at<double>(0, 2) += x;
    m.at<double>(1, 2) += y;
    cv::warpAffine(object, frame, m, frame.size(), cv::INTER_LINEAR, cv::BORDER_TRANSPARENT);
}

// A smooth Lissajous path of the object's centre: amplitudes, periods per cycle, phase.
cv::Point2d lissajous(int f, double ax, double ay, double cx, double cy, double phase = 0) {
    const double t = phase_of(f);
    return {kWidth / 2.0 + ax * std::sin(kTau * cx * t),
            kHeight / 2.0 + ay * std::sin(kTau * cy * t + phase)};
}

cv::Rect2f box_at(cv::Point2d centre, cv::Size size) {
    return {static_cast<float>(centre.x - size.width / 2.0),
            static_cast<float>(centre.y - size.height / 2.0), static_cast<float>(size.width),
            static_cast<float>(size.height)};
}

// Sensor noise, then the frame as 8 bits.
void add_noise(cv::Mat& frame, cv::RNG& rng, double sigma) {
    cv::Mat f, noise(frame.size(), CV_32FC3);
    frame.convertTo(f, CV_32FC3);
    rng.fill(noise, cv::RNG::NORMAL, 0, sigma);
    f += noise;
    f.convertTo(frame, CV_8UC3);
}

struct Photos {
    cv::Mat street, coffee, rocket, camera, cat, astronaut, coins, gravel;
};

using Render = std::function<cv::Mat(int f, cv::Rect2f& truth)>;

Render renderer(const std::string& name, const Photos& p, unsigned seed) {
    const cv::Mat cat_face = crop(p.cat, {110, 40, 260, 220}, {52, 44});
    const cv::Mat patch = crop(p.astronaut, {128, 343, 84, 84}, {44, 44});
    const cv::Mat face = crop(p.astronaut, {150, 25, 150, 170}, {40, 46});
    const auto rng = std::make_shared<cv::RNG>(seed);
    if (name == "baseline")
        return [=](int f, cv::Rect2f& t) {
            cv::Mat im = view(p.street, 210, 130);
            t = box_at(lissajous(f, 100, 60, 1, 1.5), cat_face.size());
            paste(im, cat_face, t.x, t.y);
            add_noise(im, *rng, 2);
            return im;
        };
    if (name == "illumination")
        return [=](int f, cv::Rect2f& t) {
            cv::Mat im = view(p.coffee, 140, 80);
            t = box_at(lissajous(f, 100, 60, 1, 1.5, 1.0), patch.size());
            paste(im, patch, t.x, t.y);
            const double s = phase_of(f);
            const double global = 0.875 + 0.425 * std::cos(kTau * 1.5 * s);
            const double band = -80 + (kWidth + 160) * s;  // the shadow's centre column
            cv::Mat lit;
            im.convertTo(lit, CV_32FC3);
            for (int x = 0; x < kWidth; ++x) {
                const double d = std::abs(x - band) / 60;
                const double shade = d < 1 ? 1 - 0.45 * (1 - d * d) : 1;
                lit.col(x) *= global * shade;
            }
            lit.convertTo(im, CV_8UC3);
            add_noise(im, *rng, 2);
            return im;
        };
    if (name == "occlusion") {
        const cv::Mat strip = crop(p.gravel, {100, 0, 28, 240}, {28, 240});
        return [=](int f, cv::Rect2f& t) {
            cv::Mat im = view(p.rocket, 160, 100);
            const double s = phase_of(f);
            t = box_at({160 + 70 * std::sin(kTau * s), 120 + 30 * std::sin(2 * kTau * s)},
                       cat_face.size());
            paste(im, cat_face, t.x, t.y);
            paste(im, strip, 330 - 400 * s, 0);
            add_noise(im, *rng, 2);
            return im;
        };
    }
    if (name == "distractor") {
        const cv::Mat coin = crop(p.coins, {78, 98, 50, 50}, {44, 44});
        const cv::Mat other = crop(p.coins, {180, 100, 50, 50}, {44, 44});
        return [=](int f, cv::Rect2f& t) {
            cv::Mat im = view(p.coffee, 60, 120);
            const double s = phase_of(f);
            const cv::Rect2f d =
                box_at({260 - 200 * s, 128 - 20 * std::sin(kTau * s)}, other.size());
            paste(im, other, d.x, d.y);
            t = box_at({60 + 200 * s, 120 + 20 * std::sin(kTau * s)}, coin.size());
            paste(im, coin, t.x, t.y);
            add_noise(im, *rng, 2);
            return im;
        };
    }
    if (name == "shake")
        return [=](int f, cv::Rect2f& t) {
            const int jx = rng->uniform(-12, 13), jy = rng->uniform(-12, 13);
            cv::Mat im = view(p.street, 210 + jx, 130 + jy);
            const cv::Point2d c = lissajous(f, 60, 40, 1, 1.5);
            t = box_at({c.x - jx, c.y - jy}, face.size());
            paste(im, face, t.x, t.y);
            add_noise(im, *rng, 2);
            return im;
        };
    if (name == "appearance")
        return [=](int f, cv::Rect2f& t) {
            cv::Mat im = view(p.rocket, 100, 60);
            const double s = std::min(1.0, static_cast<double>(f) / (kCycle - 1));
            cv::Mat other, object;
            cv::resize(face, other, cat_face.size(), 0, 0, cv::INTER_AREA);
            cv::addWeighted(cat_face, 1 - s, other, s, 0, object);
            t = box_at({160 + 50 * std::cos(kTau * s), 120 + 50 * std::sin(kTau * s)},
                       object.size());
            paste(im, object, t.x, t.y, 15 * std::sin(std::numbers::pi * s));
            add_noise(im, *rng, 2);
            return im;
        };
    if (name == "fast")
        return [=](int f, cv::Rect2f& t) {
            cv::Mat im = view(p.street, 150, 100);
            t = box_at(lissajous(f, 110, 80, 3, 2), patch.size());
            paste(im, patch, t.x, t.y);
            add_noise(im, *rng, 2);
            return im;
        };
    // low_contrast
    return [=](int f, cv::Rect2f& t) {
        cv::Mat im = view(p.camera, 96, 136);
        t = box_at(lissajous(f, 100, 60, 1, 1.5, 2.0), cat_face.size());
        paste(im, cat_face, t.x, t.y);
        im.convertTo(im, CV_8UC3, 0.25, 128 * 0.75);
        add_noise(im, *rng, 3);
        return im;
    };
}

std::string version_of(const fs::path& photos) {
    std::ifstream f(photos / "skimage" / "VERSION");
    std::string v;
    std::getline(f, v);
    return v;
}

}  // namespace

std::vector<SequenceInfo> track_sequence_list(int frames) {
    return specs(frames);
}

std::vector<SequenceInfo> make_sequences(const fs::path& photos, const fs::path& out, int frames,
                                         unsigned seed, bool progress, std::string& error) {
    if (frames < 10) {
        error = "a sequence needs at least 10 frames";
        return {};
    }
    Photos p;
    for (auto [m, name] : {std::pair{&p.street, "motorcycle_left.png"},
                           {&p.coffee, "coffee.png"},
                           {&p.rocket, "rocket.jpg"},
                           {&p.camera, "camera.png"},
                           {&p.cat, "chelsea.png"},
                           {&p.astronaut, "astronaut.png"},
                           {&p.coins, "coins.png"},
                           {&p.gravel, "gravel.png"}}) {
        *m = load(photos, name, error);
        if (m->empty()) return {};
    }
    const std::vector<SequenceInfo> list = specs(frames);
    nlohmann::json manifest;
    manifest["photographs"] = {{"package", "python3-skimage"}, {"version", version_of(photos)}};
    manifest["frame_size"] = {kWidth, kHeight};
    manifest["seed"] = seed;
    Progress bar("writing the sequences", list.size() * static_cast<std::size_t>(frames), progress);
    std::size_t done = 0;
    for (std::size_t i = 0; i < list.size(); ++i) {
        const SequenceInfo& s = list[i];
        const fs::path dir = out / s.name;
        std::error_code ec;
        fs::create_directories(dir, ec);
        std::ofstream truth(dir / "groundtruth.txt");
        if (ec || !truth) {
            error = fmt::format("cannot write into {}", dir.string());
            return {};
        }
        const Render render = renderer(s.name, p, seed + static_cast<unsigned>(i));
        for (int f = 0; f < frames; ++f) {
            cv::Rect2f t;
            const cv::Mat im = render(f, t);
            const fs::path file = dir / fmt::format("{:05d}.png", f);
            if (!cv::imwrite(file.string(), im)) {
                error = fmt::format("cannot write {}", file.string());
                return {};
            }
            truth << fmt::format("{:.3f},{:.3f},{:.3f},{:.3f}\n", t.x, t.y, t.width, t.height);
            bar.tick(++done);
        }
        manifest["sequences"].push_back({{"name", s.name}, {"what", s.what}, {"frames", frames}});
    }
    std::ofstream(out / "sequences.json") << manifest.dump(1) << "\n";
    return list;
}

bool read_sequence(const fs::path& dir, Sequence& s, bool need_truth, std::string& error) {
    s = {};
    s.name = dir.filename().string();
    std::vector<fs::path> files;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
        std::string ext = e.path().extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(),
                       [](unsigned char c) { return std::tolower(c); });
        if (e.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg"))
            files.push_back(e.path());
    }
    if (ec || files.empty()) {
        error = fmt::format("{}: no .png or .jpg frames", dir.string());
        return false;
    }
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
        cv::Mat m = cv::imread(f.string(), cv::IMREAD_COLOR);
        if (m.empty()) {
            error = fmt::format("{}: not an image OpenCV reads", f.string());
            return false;
        }
        s.frames.push_back(std::move(m));
    }
    std::ifstream truth(dir / "groundtruth.txt");
    if (!truth) {
        if (!need_truth) return true;
        error = fmt::format("{}: no groundtruth.txt", dir.string());
        return false;
    }
    std::string line;
    int n = 0;
    while (std::getline(truth, line)) {
        ++n;
        std::replace(line.begin(), line.end(), ',', ' ');
        std::istringstream in(line);
        float x, y, w, h;
        std::string rest;
        if (!(in >> x >> y >> w >> h) || (in >> rest) || !(w > 0) || !(h > 0) ||
            !std::isfinite(x) || !std::isfinite(y)) {
            error = fmt::format("{}/groundtruth.txt line {}: not x,y,w,h", dir.string(), n);
            return false;
        }
        s.truth.emplace_back(x, y, w, h);
    }
    if (s.truth.size() != s.frames.size()) {
        error = fmt::format("{}: {} frames but {} ground-truth boxes", dir.string(),
                            s.frames.size(), s.truth.size());
        return false;
    }
    return true;
}

}  // namespace solar::cli
