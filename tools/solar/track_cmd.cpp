// `solar track` and `solar bench track` (track_cmd.hpp): core/track's distribution-field tracker
// on a user's video, and against OpenCV's KCF, CSRT and MIL on the benchmark's sequences with
// VOT's supervised protocol (re-initialised 5 frames after a failure; accuracy without the 10
// frames after a re-initialisation).
#include "track_cmd.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/tracking.hpp>
#include <opencv2/video/tracking.hpp>
#include <opencv2/videoio.hpp>
#include <solar/host_sim/scenario.hpp>
#include <solar/track/df_tracker.hpp>
#include <string>
#include <vector>

#include "channels_cmd.hpp"
#include "machine.hpp"
#include "plot/plot.hpp"
#include "progress.hpp"
#include "track_sequences.hpp"
#include "vot.hpp"

namespace solar::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using Df = track::DfTracker<32, 32, 15, 12>;  // 32 x 32 patch, 15 channels, search radius 12

track::Box to_box(const cv::Rect2f& r) {
    return {r.x, r.y, r.width, r.height};
}
cv::Rect2f to_rect(const track::Box& b) {
    return {b.x, b.y, b.w, b.h};
}

features::ImageView view_of(const cv::Mat& rgb) {
    return {rgb.data, rgb.cols, rgb.rows, static_cast<int>(rgb.step[0]), rgb.channels()};
}

class DfAny final : public AnyTracker {
public:
    explicit DfAny(const track::TrackParams& p) : t_(std::make_unique<Df>()), params_(p) {
        ok_ = p.valid();
    }
    [[nodiscard]] bool params_ok() const { return ok_; }
    bool init(const cv::Mat&, const cv::Mat& rgb, const cv::Rect2f& box) override {
        // A fresh tracker each start (parameters are fixed once one has tracked).
        t_ = std::make_unique<Df>();
        running_ = t_->set_params(params_) &&
                   t_->init(view_of(rgb), to_box(box)) == track::TrackStatus::kOk;
        return running_;
    }
    cv::Rect2f update(const cv::Mat&, const cv::Mat& rgb) override {
        if (!running_) return {};  // could not start here: no box until the next start
        last_ = t_->track(view_of(rgb));
        return to_rect(last_.box);
    }
    [[nodiscard]] const track::TrackResult& last() const { return last_; }

private:
    std::unique_ptr<Df> t_;  // 1.2 MB (the car keeps one in static storage)
    track::TrackParams params_;
    track::TrackResult last_;
    bool ok_ = false, running_ = false;
};

class OpenCvAny final : public AnyTracker {
public:
    explicit OpenCvAny(std::string kind) : kind_(std::move(kind)) {}
    bool init(const cv::Mat& bgr, const cv::Mat&, const cv::Rect2f& box) override {
        if (kind_ == "kcf")
            t_ = cv::TrackerKCF::create();
        else if (kind_ == "csrt")
            t_ = cv::TrackerCSRT::create();
        else
            t_ = cv::TrackerMIL::create();
        box_ = box;
        try {
            t_->init(bgr, cv::Rect(box));
        } catch (const cv::Exception&) {
            t_.reset();  // cannot start here: no box until the next initialisation
            box_ = {};
            return false;
        }
        return true;
    }
    // A tracker that says it lost the target keeps its last box (VOT would score it 0 at once;
    // this is the kinder reading, for OpenCV's).
    cv::Rect2f update(const cv::Mat& bgr, const cv::Mat&) override {
        if (!t_) return {};
        try {
            cv::Rect r;
            if (t_->update(bgr, r)) box_ = r;
        } catch (const cv::Exception&) {
            box_ = {};
        }
        return box_;
    }

private:
    std::string kind_;
    cv::Ptr<cv::Tracker> t_;
    cv::Rect2f box_;
};

struct Entry {
    std::string name;
    std::string what;
    track::TrackParams params;
    bool ours = false;
};

std::vector<Entry> all_trackers() {
    track::TrackParams coherence, spread, plain, q1;
    spread.compare = track::Compare::kSpread;
    plain.compare = track::Compare::kPlain;
    q1.q = 1;
    return {
        {"df", "ours: coherence-weighted L1, q = 4 (the default)", coherence, true},
        {"df_spread", "ours: spread-weighted L1, q = 4", spread, true},
        {"df_plain", "ours: unweighted L1, q = 4 (ablation)", plain, true},
        {"df_q1", "ours: coherence-weighted L1, q = 1, the running mean (ablation)", q1, true},
        {"kcf", "OpenCV's KCF (contrib tracking)", {}, false},
        {"csrt", "OpenCV's CSRT (contrib tracking)", {}, false},
        {"mil", "OpenCV's MIL (video)", {}, false},
    };
}

std::unique_ptr<AnyTracker> make_tracker(const Entry& e) {
    if (e.ours) return std::make_unique<DfAny>(e.params);
    return std::make_unique<OpenCvAny>(e.name);
}

// ---- solar bench track ------------------------------------------------------------------------

struct BenchOptions {
    std::string out;
    std::string sequences;  // a folder `make_sequences` wrote; default: generate into OUT
    int frames = 150;
    unsigned seed = 7;
    std::vector<std::string> trackers;
    bool tiny = false;
    bool progress = true;
};

struct Overall {
    double accuracy = 0, robustness = 0, fps = 0;
    int failures = 0, frames = 0;
};

int run_bench(const BenchOptions& o) {
    cv::setNumThreads(1);  // every tracker single-threaded, as ours is
    std::vector<Entry> entries;
    for (const Entry& e : all_trackers())
        if (o.trackers.empty() ||
            std::find(o.trackers.begin(), o.trackers.end(), e.name) != o.trackers.end())
            entries.push_back(e);
    if (entries.empty()) {
        std::cerr << "solar bench track: no tracker of that name (df, df_spread, df_plain, df_q1, "
                     "kcf, csrt, mil)\n";
        return 2;
    }
    const fs::path out(o.out);
    std::error_code ec;
    fs::create_directories(out, ec);
    std::string error;
    fs::path dir = o.sequences.empty() ? out / "sequences" : fs::path(o.sequences);
    std::vector<SequenceInfo> infos;
    if (o.sequences.empty()) {
        infos = make_sequences(host_sim::photos_dir(), dir, o.frames, o.seed, o.progress, error);
        if (infos.empty()) {
            std::cerr << "solar bench track: " << error << "\n";
            return 2;
        }
    } else {
        std::ifstream f(dir / "sequences.json");
        if (!f) {
            std::cerr << "solar bench track: " << dir.string()
                      << " has no sequences.json (a folder `solar bench track` wrote)\n";
            return 2;
        }
        try {
            const auto m = nlohmann::json::parse(f);
            for (const auto& s : m.at("sequences"))
                infos.push_back({s.at("name"), s.at("what"), s.at("frames")});
        } catch (const std::exception& e) {
            std::cerr << "solar bench track: " << (dir / "sequences.json").string() << ": "
                      << e.what() << "\n";
            return 2;
        }
    }

    // results[tracker][sequence]
    std::vector<std::vector<SupervisedRun>> results(entries.size());
    std::size_t total = 0;
    for (const auto& i : infos) total += static_cast<std::size_t>(i.frames) * entries.size();
    Progress bar("tracking", total, o.progress);
    std::size_t done = 0;
    for (const SequenceInfo& info : infos) {
        Sequence s;
        if (!read_sequence(dir / info.name, s, true, error)) {
            std::cerr << "solar bench track: " << error << "\n";
            return 2;
        }
        std::vector<cv::Mat> rgb(s.frames.size());
        for (std::size_t i = 0; i < s.frames.size(); ++i)
            cv::cvtColor(s.frames[i], rgb[i], cv::COLOR_BGR2RGB);
        for (std::size_t k = 0; k < entries.size(); ++k) {
            const auto t = make_tracker(entries[k]);
            results[k].push_back(run_supervised(*t, s, rgb));
            done += s.frames.size();
            bar.tick(done);
        }
    }

    std::vector<Overall> overall(entries.size());
    for (std::size_t k = 0; k < entries.size(); ++k) {
        Overall& a = overall[k];
        double seconds = 0;
        int updates = 0;
        for (std::size_t q = 0; q < infos.size(); ++q) {
            const SupervisedRun& r = results[k][q];
            a.accuracy += r.accuracy / static_cast<double>(infos.size());
            a.failures += r.failures;
            a.frames += r.frames;
            seconds += r.seconds;
            updates += r.updates;
        }
        a.robustness = 100.0 * a.failures / std::max(1, a.frames);
        a.fps = seconds > 0 ? updates / seconds : 0;
    }
    auto index = [&](const std::string& name) -> int {
        for (std::size_t k = 0; k < entries.size(); ++k)
            if (entries[k].name == name) return static_cast<int>(k);
        return -1;
    };

    // ---- report.json
    nlohmann::json j;
    j["machine"] = {{"cpu", cpu_name()}, {"cpus", cpu_count()}, {"threads", 1}};
    j["protocol"] = fmt::format(
        "VOT supervised: every tracker starts on the true box rounded to whole pixels; a failure "
        "is an overlap of 0, and the tracker is started again on the true box {} frames later; "
        "accuracy is the mean overlap per sequence without the first {} frames from every start "
        "(the start itself included), then the mean over sequences; robustness is failures per "
        "100 frames; frames per second over update() calls alone",
        kReinitAfter, kBurnIn);
    j["sequences"] = nlohmann::json::array();
    for (const auto& i : infos)
        j["sequences"].push_back({{"name", i.name}, {"what", i.what}, {"frames", i.frames}});
    for (std::size_t k = 0; k < entries.size(); ++k) {
        nlohmann::json t;
        t["name"] = entries[k].name;
        t["what"] = entries[k].what;
        t["accuracy"] = overall[k].accuracy;
        t["robustness"] = overall[k].robustness;
        t["failures"] = overall[k].failures;
        t["fps"] = overall[k].fps;
        if (entries[k].ours)
            t["params"] = {{"compare", track::to_string(entries[k].params.compare)},
                           {"q", entries[k].params.q},
                           {"learn_rate", entries[k].params.learn_rate},
                           {"patch", {Df::kPatchW, Df::kPatchH}},
                           {"channels", Df::kChannels},
                           {"radius", Df::kRadius}};
        for (std::size_t q = 0; q < infos.size(); ++q) {
            const SupervisedRun& r = results[k][q];
            t["per_sequence"][infos[q].name] = {
                {"accuracy", r.accuracy},
                {"failures", r.failures},
                {"fps", r.seconds > 0 ? r.updates / r.seconds : 0.0},
                {"overlaps", r.overlaps}};
        }
        j["trackers"].push_back(t);
    }
    const int df = index("df"), kcf = index("kcf"), csrt = index("csrt");
    if (df >= 0 && kcf >= 0 && csrt >= 0) {
        const Overall &a = overall[static_cast<std::size_t>(df)],
                      &b = overall[static_cast<std::size_t>(kcf)],
                      &c = overall[static_cast<std::size_t>(csrt)];
        j["meets"] = {{"robustness_better_than_kcf", a.robustness < b.robustness},
                      {"accuracy_within_0.05_of_csrt", a.accuracy >= c.accuracy - 0.05},
                      {"fps_at_least_3x_csrt", a.fps >= 3 * c.fps},
                      {"fps_over_csrt", c.fps > 0 ? a.fps / c.fps : 0.0}};
    }
    std::ofstream(out / "report.json") << j.dump(1) << "\n";

    // ---- report.md
    std::ofstream md(out / "report.md");
    md << "# solar bench track\n\n"
       << fmt::format("Machine: {} ({} CPUs); every tracker single-threaded. {}.\n\n", cpu_name(),
                      cpu_count(), j["protocol"].get<std::string>());
    md << "| tracker | what | accuracy | robustness (failures / 100 frames) | failures | fps |\n"
          "|---|---|---|---|---|---|\n";
    for (std::size_t k = 0; k < entries.size(); ++k)
        md << fmt::format("| {} | {} | {:.3f} | {:.2f} | {} | {:.0f} |\n", entries[k].name,
                          entries[k].what, overall[k].accuracy, overall[k].robustness,
                          overall[k].failures, overall[k].fps);
    md << "\nPer sequence: accuracy / failures\n\n| sequence | what |";
    for (const Entry& e : entries) md << " " << e.name << " |";
    md << "\n|---|---|";
    for (std::size_t k = 0; k < entries.size(); ++k) md << "---|";
    md << "\n";
    for (std::size_t q = 0; q < infos.size(); ++q) {
        md << "| " << infos[q].name << " | " << infos[q].what << " |";
        for (std::size_t k = 0; k < entries.size(); ++k)
            md << fmt::format(" {:.3f} / {} |", results[k][q].accuracy, results[k][q].failures);
        md << "\n";
    }
    if (j.contains("meets")) {
        md << "\n| acceptance | met |\n|---|---|\n";
        for (const auto& [key, v] : j["meets"].items())
            md << "| " << key << " | " << v.dump() << " |\n";
    }

    // ---- ar.png: VOT's accuracy-robustness plot (reliability exp(-30 F / N) against accuracy)
    plot::Panel p;
    p.title = "accuracy against robustness (VOT: top right is best)";
    p.x_label = "robustness: exp(-30 x failures / frames)";
    p.y_label = "accuracy (mean overlap)";
    p.x_lo = 0;
    p.x_hi = 1;
    p.y_lo = 0;
    p.y_hi = 1;
    for (std::size_t k = 0; k < entries.size(); ++k) {
        plot::Series s;
        s.label = entries[k].name;
        s.points = true;
        s.x = {std::exp(-30.0 * overall[k].failures / std::max(1, overall[k].frames))};
        s.y = {overall[k].accuracy};
        p.series.push_back(std::move(s));
    }
    if (!plot::write_png((out / "ar.png").string(), plot::render({p}, 900, 640))) return 2;

    fmt::print("{:<14} {:>9} {:>11} {:>9} {:>8}\n", "tracker", "accuracy", "robustness", "failures",
               "fps");
    for (std::size_t k = 0; k < entries.size(); ++k)
        fmt::print("{:<14} {:>9.3f} {:>11.2f} {:>9} {:>8.0f}\n", entries[k].name,
                   overall[k].accuracy, overall[k].robustness, overall[k].failures, overall[k].fps);
    fmt::print("report: {}\n", (out / "report.md").string());
    return 0;
}

// ---- solar track ------------------------------------------------------------------------------

struct TrackOptions {
    std::string video, frames, out;
    std::vector<float> init;
    std::string compare = "coherence";
    float q = 4, learn_rate = 0.05f;
    bool progress = true;
};

int run_track(const TrackOptions& o) {
    track::TrackParams params;
    params.q = o.q;
    params.learn_rate = o.learn_rate;
    params.compare = o.compare == "spread"  ? track::Compare::kSpread
                     : o.compare == "plain" ? track::Compare::kPlain
                                            : track::Compare::kCoherence;
    DfAny tracker(params);
    if (!tracker.params_ok()) {
        std::cerr << "solar track: invalid parameters (q in 1 .. 64, learn rate in (0, 1])\n";
        return 2;
    }
    // The frames: from a video (OpenCV's videoio) or a folder of images.
    cv::VideoCapture cap;
    Sequence folder;
    std::size_t total = 0;
    std::string error;
    if (!o.video.empty()) {
        if (!cap.open(o.video)) {
            std::cerr << "solar track: cannot open the video " << o.video << "\n";
            return 2;
        }
        const double n = cap.get(cv::CAP_PROP_FRAME_COUNT);
        total = n > 0 ? static_cast<std::size_t>(n) : 0;
    } else {
        if (!read_sequence(o.frames, folder, false, error)) {
            std::cerr << "solar track: " << error << "\n";
            return 2;
        }
        total = folder.frames.size();
    }
    std::size_t next = 0;
    auto read = [&](cv::Mat& bgr) {
        if (!o.video.empty()) return cap.read(bgr) && !bgr.empty();
        if (next >= folder.frames.size()) return false;
        bgr = folder.frames[next++];
        return true;
    };

    const fs::path out(o.out);
    std::error_code ec;
    fs::create_directories(out, ec);
    cv::Mat bgr, rgb;
    if (!read(bgr)) {
        std::cerr << "solar track: no frame to start on\n";
        return 2;
    }
    const cv::Rect2f start(o.init[0], o.init[1], o.init[2], o.init[3]);
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    if (!tracker.init(bgr, rgb, start)) {
        std::cerr << fmt::format(
            "solar track: the box {},{},{},{} is not inside the {} x {} frame\n", start.x, start.y,
            start.width, start.height, bgr.cols, bgr.rows);
        return 2;
    }
    const fs::path video_path = out / "track.avi";
    const double source_fps = o.video.empty() ? 0 : cap.get(cv::CAP_PROP_FPS);
    cv::VideoWriter writer(video_path.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                           source_fps > 0 ? source_fps : 30, bgr.size());
    if (!writer.isOpened()) {
        std::cerr << "solar track: cannot write " << video_path.string() << "\n";
        return 2;
    }
    auto annotate = [&](cv::Mat im, const cv::Rect2f& box, const std::string& text) {
        cv::rectangle(im, box, cv::Scalar(0, 255, 0), 2);
        cv::putText(im, text, {6, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 255, 255), 1);
        writer.write(im);
    };
    nlohmann::json frames = nlohmann::json::array();
    frames.push_back(
        {{"frame", 0}, {"box", {start.x, start.y, start.width, start.height}}, {"init", true}});
    annotate(bgr.clone(), start, "0: init");
    Progress bar("tracking", total, o.progress && total > 0);
    int f = 1;
    double seconds = 0;
    for (; read(bgr); ++f) {
        cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
        const auto t0 = Clock::now();
        const cv::Rect2f box = tracker.update(bgr, rgb);
        const double s = std::chrono::duration<double>(Clock::now() - t0).count();
        seconds += s;
        const track::TrackResult& r = tracker.last();
        frames.push_back({{"frame", f},
                          {"box", {box.x, box.y, box.width, box.height}},
                          {"distance", r.distance},
                          {"coherence", r.coherence},
                          {"evaluations", r.evaluations},
                          {"us", s * 1e6}});
        annotate(bgr.clone(), box,
                 fmt::format("{}: distance {:.3f} coherence {:.2f}", f, r.distance, r.coherence));
        bar.tick(static_cast<std::size_t>(f + 1));
    }
    nlohmann::json j;
    j["source"] = o.video.empty() ? o.frames : o.video;
    j["params"] = {{"compare", track::to_string(params.compare)},
                   {"q", params.q},
                   {"learn_rate", params.learn_rate}};
    j["frames"] = std::move(frames);
    j["fps"] = seconds > 0 ? (f - 1) / seconds : 0.0;
    std::ofstream(out / "track.json") << j.dump(1) << "\n";
    fmt::print("{} frames tracked after the first at {:.0f} fps; {} and {}\n", f - 1,
               j["fps"].get<double>(), (out / "track.json").string(), video_path.string());
    return 0;
}

}  // namespace

void add_track_command(CLI::App& app) {
    auto o = std::make_shared<TrackOptions>();
    auto* c = app.add_subcommand("track",
                                 "Track an object through a video or a folder of frames with the "
                                 "channel distribution-field tracker");
    auto* video =
        c->add_option("--video", o->video, "A video file OpenCV reads")->check(CLI::ExistingFile);
    auto* frames =
        c->add_option("--frames", o->frames, "A folder of .png/.jpg frames, in name order")
            ->check(CLI::ExistingDirectory);
    video->excludes(frames);
    c->add_option("--init", o->init, "The object's box in the first frame: x,y,w,h (pixels)")
        ->required()
        ->delimiter(',')
        ->expected(4);
    c->add_option("--out", o->out, "Folder for track.json and the annotated track.avi")->required();
    c->add_option("--compare", o->compare, "How pixels are weighted: coherence, spread or plain")
        ->check(CLI::IsMember({"coherence", "spread", "plain"}))
        ->capture_default_str();
    c->add_option("--q", o->q, "The power of the model update (1: running mean)")
        ->capture_default_str();
    c->add_option("--learn-rate", o->learn_rate, "The update's rate λ")->capture_default_str();
    c->add_flag("!--no-progress", o->progress, "No progress bar");
    c->callback([o, video, frames] {
        if (video->count() + frames->count() != 1) {
            std::cerr << "solar track: give --video FILE or --frames DIR\n";
            exit_code() = 2;
            return;
        }
        exit_code() = run_track(*o);
    });
}

void add_track_bench_command(CLI::App& bench) {
    auto o = std::make_shared<BenchOptions>();
    auto* c = bench.add_subcommand(
        "track",
        "The distribution-field tracker against OpenCV's KCF, CSRT and MIL, VOT's figures");
    c->add_option("--out", o->out, "Folder for report.json, report.md and ar.png")->required();
    c->add_option(
         "--sequences", o->sequences,
         "A folder of sequences an earlier run wrote (default: generate into OUT/sequences)")
        ->check(CLI::ExistingDirectory);
    c->add_option("--frames", o->frames, "Frames per generated sequence")
        ->capture_default_str()
        ->check(CLI::Range(10, 150));  // one cycle of the paths and changes
    c->add_option("--seed", o->seed, "Seed of the generated sequences' noise and shaking")
        ->capture_default_str();
    c->add_option("--trackers", o->trackers,
                  "Only these: df, df_spread, df_plain, df_q1, kcf, csrt, mil (default: all)");
    c->add_flag("--tiny", o->tiny,
                "20 frames a sequence: every code path in seconds (the tests' run)");
    c->add_flag("!--no-progress", o->progress, "No progress bars");
    c->callback([o] {
        if (o->tiny) o->frames = 20;
        exit_code() = run_bench(*o);
    });
}

}  // namespace solar::cli
