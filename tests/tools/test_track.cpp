// `solar bench track --tiny` and `solar track` as a user runs them: the sequences generated from
// the photographs with their ground truth, every tracker run and scored, the report and the
// plot written; a folder of frames and a video tracked, annotated and logged; bad input refused.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "cli_run.hpp"

namespace {

namespace fs = std::filesystem;

using solar::test::read_json;
int run(const std::string& args) {
    return solar::test::run_cli(args);
}

std::vector<std::vector<float>> ground_truth(const fs::path& seq) {
    std::ifstream f(seq / "groundtruth.txt");
    std::vector<std::vector<float>> out;
    std::string line;
    while (std::getline(f, line)) {
        std::vector<float> b(4);
        EXPECT_EQ(std::sscanf(line.c_str(), "%f,%f,%f,%f", &b[0], &b[1], &b[2], &b[3]), 4) << line;
        out.push_back(b);
    }
    return out;
}

std::string fmt_box(const std::vector<float>& b) {
    std::ostringstream s;
    s << b[0] << "," << b[1] << "," << b[2] << "," << b[3];
    return s.str();
}

float iou(const std::vector<float>& a, const std::vector<float>& b) {
    const float ix = std::min(a[0] + a[2], b[0] + b[2]) - std::max(a[0], b[0]);
    const float iy = std::min(a[1] + a[3], b[1] + b[3]) - std::max(a[1], b[1]);
    if (ix <= 0 || iy <= 0) return 0;
    return ix * iy / (a[2] * a[3] + b[2] * b[3] - ix * iy);
}

class TrackCli : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        // One folder per process: ctest runs each test of this suite in a process of its own,
        // two at once.
        out_ = fs::temp_directory_path() / ("solar_track_tiny_" + std::to_string(::getpid()));
        fs::remove_all(out_);
        status_ = run("bench track --tiny --no-progress --out " + out_.string());
    }
    static void TearDownTestSuite() { fs::remove_all(out_); }
    static inline fs::path out_;
    static inline int status_ = -1;
};

TEST_F(TrackCli, TheBenchmarkGeneratesItsSequencesAndScoresEveryTracker) {
    ASSERT_EQ(status_, 0);
    const auto seqs = read_json(out_ / "sequences" / "sequences.json");
    EXPECT_EQ(seqs["photographs"]["package"], "python3-skimage");
    std::set<std::string> names;
    for (const auto& s : seqs["sequences"]) {
        const std::string name = s["name"];
        names.insert(name);
        const fs::path dir = out_ / "sequences" / name;
        const auto truth = ground_truth(dir);
        ASSERT_EQ(truth.size(), 20u) << name;
        const cv::Mat first = cv::imread((dir / "00000.png").string());
        ASSERT_EQ(first.cols, 320) << name;
        ASSERT_EQ(first.rows, 240) << name;
        ASSERT_TRUE(fs::exists(dir / "00019.png")) << name;
        // The target moves (or the camera does) and stays in view.
        double moved = 0;
        for (const auto& b : truth) {
            moved = std::max(moved,
                             double(std::abs(b[0] - truth[0][0]) + std::abs(b[1] - truth[0][1])));
            EXPECT_GT(b[0] + b[2], 0.f);
            EXPECT_LT(b[0], 320.f);
        }
        EXPECT_GT(moved, 2.0) << name;
    }
    EXPECT_EQ(names, (std::set<std::string>{"baseline", "illumination", "occlusion", "distractor",
                                            "shake", "appearance", "fast", "low_contrast"}));

    const auto j = read_json(out_ / "report.json");
    std::set<std::string> trackers;
    for (const auto& t : j["trackers"]) {
        trackers.insert(t["name"].get<std::string>());
        EXPECT_GT(t["fps"].get<double>(), 0.0) << t["name"];
        EXPECT_EQ(t["per_sequence"].size(), 8u);
        for (const auto& [seq, r] : t["per_sequence"].items())
            EXPECT_EQ(r["overlaps"].size(), 20u) << seq;
    }
    EXPECT_EQ(trackers, (std::set<std::string>{"df", "df_spread", "df_plain", "df_q1", "kcf",
                                               "csrt", "mil"}));
    // Ours follows the plain sequence's target the whole way.
    for (const auto& t : j["trackers"])
        if (t["name"] == "df") {
            EXPECT_EQ(t["per_sequence"]["baseline"]["failures"], 0);
            EXPECT_GT(t["per_sequence"]["baseline"]["accuracy"].get<double>(), 0.7);
        }
    // The acceptance figures are judged in the report (not here: 20 frames a sequence).
    EXPECT_TRUE(j["meets"]["fps_at_least_3x_csrt"].is_boolean());
    EXPECT_GT(j["meets"]["fps_over_csrt"].get<double>(), 0.0);
    const cv::Mat plot = cv::imread((out_ / "ar.png").string());
    EXPECT_GT(plot.cols, 400);
    std::ifstream md(out_ / "report.md");
    const std::string text((std::istreambuf_iterator<char>(md)), {});
    EXPECT_NE(text.find("| df | ours: coherence-weighted L1"), std::string::npos);
    EXPECT_NE(text.find("| shake |"), std::string::npos);

    // A second run on the same sequences, only two trackers.
    const fs::path again = out_ / "again";
    ASSERT_EQ(run("bench track --no-progress --trackers df kcf --sequences " +
                  (out_ / "sequences").string() + " --out " + again.string()),
              0);
    EXPECT_EQ(read_json(again / "report.json")["trackers"].size(), 2u);
    fs::remove_all(again);
}

TEST_F(TrackCli, TrackingAFolderOfFramesAndAVideoWritesTheBoxesAndTheAnnotatedVideo) {
    ASSERT_EQ(status_, 0);
    const fs::path seq = out_ / "sequences" / "baseline";
    const auto truth = ground_truth(seq);
    const std::string init = fmt_box(truth[0]);
    // A video of the same frames, as a camera would record it.
    const fs::path video = out_ / "baseline.avi";
    {
        cv::VideoWriter w(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30,
                          {320, 240});
        ASSERT_TRUE(w.isOpened());
        for (int f = 0; f < 20; ++f)
            w.write(cv::imread((seq / cv::format("%05d.png", f)).string()));
    }
    for (const std::string& source : {"--frames " + seq.string(), "--video " + video.string()}) {
        SCOPED_TRACE(source);
        const fs::path out = out_ / "track_out";
        fs::remove_all(out);
        ASSERT_EQ(
            run("track --no-progress " + source + " --init " + init + " --out " + out.string()), 0);
        const auto j = read_json(out / "track.json");
        ASSERT_EQ(j["frames"].size(), 20u);
        double mean = 0;
        for (std::size_t f = 1; f < 20; ++f) {
            const auto& e = j["frames"][f];
            mean += double(iou(e["box"].get<std::vector<float>>(), truth[f])) / 19;
            EXPECT_LT(e["distance"].get<double>(), 0.5);  // on the target all the way
        }
        EXPECT_GT(mean, 0.7);
        cv::VideoCapture cap((out / "track.avi").string());
        ASSERT_TRUE(cap.isOpened());
        int frames = 0;
        for (cv::Mat m; cap.read(m);) ++frames;
        EXPECT_EQ(frames, 20);
    }
}

TEST_F(TrackCli, BadInputIsRefused) {
    ASSERT_EQ(status_, 0);
    const std::string seq = (out_ / "sequences" / "baseline").string();
    const std::string out = (out_ / "bad").string();
    EXPECT_NE(run("track --frames " + seq + " --out " + out), 0);               // no --init
    EXPECT_NE(run("track --frames " + seq + " --init 1,2,3 --out " + out), 0);  // 3 numbers
    EXPECT_NE(run("track --init 10,10,20,20 --out " + out), 0);                 // no source
    EXPECT_NE(run("track --frames " + seq + " --video " + seq +
                  "/00000.png --init 10,10,20,20 --out " + out),
              0);
    EXPECT_EQ(run("track --frames " + seq + " --init 400,10,20,20 --out " + out), 2);  // outside
    EXPECT_EQ(run("track --frames " + seq + " --init 10,10,20,20 --q 0.5 --out " + out), 2);
    EXPECT_NE(run("track --frames /nonexistent --init 10,10,20,20 --out " + out), 0);
    {
        std::ofstream junk(out_ / "junk.avi");
        junk << "not a video";
    }
    // Refused: 2, or under the sanitizers possibly the leak checker's own status, from OpenCV's
    // FFmpeg giving up on the file (seen in the host-asan build).
    EXPECT_NE(
        run("track --video " + (out_ / "junk.avi").string() + " --init 10,10,20,20 --out " + out),
        0);
    EXPECT_EQ(run("bench track --trackers nothing --out " + out), 2);
    EXPECT_EQ(run("bench track --sequences " + seq + " --out " + out), 2);  // no sequences.json
    EXPECT_NE(run("bench track --frames 3 --out " + out), 0);
    EXPECT_NE(run("bench track --frames 151 --out " + out), 0);  // past one cycle of the paths
}

}  // namespace
