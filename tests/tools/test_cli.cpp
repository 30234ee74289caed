// The `solar channels` command line as a user drives it: JSON lines, exit codes, CSV and PNG.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <solar/host_sim/board.hpp>
#include <solar/host_sim/scenario.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace {

using nlohmann::json;

struct CliRun {
    int status = -1;
    std::string out;
};

// Runs the CLI with `input` on stdin (through a temp file) and captures stdout.
CliRun run(const std::string& args, const std::string& input = "") {
    const auto dir = std::filesystem::temp_directory_path();
    const auto in_path = dir / ("solar_cli_in_" + std::to_string(::getpid()));
    { std::ofstream(in_path) << input; }
    const std::string cmd =
        std::string(SOLAR_CLI) + " " + args + " < " + in_path.string() + " 2>/dev/null";
    CliRun r;
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) return r;
    std::array<char, 4096> buf{};
    std::size_t n = 0;
    while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
    const int raw = pclose(p);
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    std::filesystem::remove(in_path);
    return r;
}

std::vector<json> lines(const std::string& out) {
    std::vector<json> v;
    std::istringstream in(out);
    std::string line;
    while (std::getline(in, line))
        if (!line.empty()) v.push_back(json::parse(line));
    return v;
}

TEST(CliChannels, EncodePrintsOneJsonLinePerValue) {
    const CliRun r = run("channels encode -n 7 --lo -1 --hi 1 --dense", "0.3\n-1\n");
    ASSERT_EQ(r.status, 0);
    const auto out = lines(r.out);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_EQ(out[0]["status"], "ok");
    EXPECT_EQ(out[0]["weights"].size(), 3u);
    EXPECT_EQ(out[0]["dense"].size(), 7u);
    double sum = 0;
    for (const auto& w : out[0]["weights"]) sum += w.get<double>();
    EXPECT_NEAR(sum, 1.5, 1e-12);
    EXPECT_EQ(out[1]["first"], 0);
}

TEST(CliChannels, EncodeFlagsBadValuesAndFailsAtTheEnd) {
    const CliRun r = run("channels encode", "nan\n5\nabc\n0\n");
    EXPECT_EQ(r.status, 1);
    const auto out = lines(r.out);
    ASSERT_EQ(out.size(), 4u);
    EXPECT_EQ(out[0]["status"], "not_finite");
    EXPECT_EQ(out[0]["weights"], json::array({0.0, 0.0, 0.0}));
    EXPECT_EQ(out[1]["status"], "above_range");
    EXPECT_EQ(out[2]["line"], 3);
    EXPECT_TRUE(out[2].contains("error"));
    EXPECT_EQ(out[3]["status"], "ok");
}

// Found by tests/fuzz (fuzz_channel_lines): a refused line that is not UTF-8 made the refusal's
// JSON throw, and the CLI died; its bytes are replaced now, and the lines after it still count.
TEST(CliChannels, ALineThatIsNotUtf8IsRefusedAndTheRestRead) {
    const CliRun r = run("channels encode", "0.5\n\xff\xfe 1\n-0.25\n");
    EXPECT_EQ(r.status, 1);
    const auto out = lines(r.out);
    ASSERT_EQ(out.size(), 3u);
    EXPECT_EQ(out[1]["line"], 2);
    EXPECT_NE(out[1]["error"].get<std::string>().find("\xEF\xBF\xBD"), std::string::npos);
    EXPECT_EQ(out[2]["status"], "ok");
}

TEST(CliChannels, DecodeFindsBothModesAndReadsEncodeOutput) {
    const CliRun two = run("channels decode --from-values", "-0.5 0.5 0.5\n");
    ASSERT_EQ(two.status, 0);
    const auto modes = lines(two.out).at(0)["modes"];
    ASSERT_EQ(modes.size(), 2u);
    EXPECT_NEAR(modes[0]["value"].get<double>(), 0.5, 1e-12);
    EXPECT_NEAR(modes[0]["evidence"].get<double>(), 2.0, 1e-12);
    EXPECT_NEAR(modes[1]["value"].get<double>(), -0.5, 1e-12);

    const CliRun enc = run("channels encode --dense -n 9", "0.25\n");
    const CliRun dec = run("channels decode -n 9", enc.out);
    ASSERT_EQ(dec.status, 0);
    EXPECT_NEAR(lines(dec.out).at(0)["modes"][0]["value"].get<double>(), 0.25, 1e-12);

    const CliRun wrong = run("channels decode -n 9", "1 2 3\n");
    EXPECT_EQ(wrong.status, 1);
}

TEST(CliChannels, ModularDecodeWrapsAroundThePeriod) {
    const CliRun r =
        run("channels decode --layout modular --lo 0 --period 360 -n 12 --from-values", "350 10\n");
    ASSERT_EQ(r.status, 0);
    const double v = lines(r.out).at(0)["modes"][0]["value"].get<double>();
    EXPECT_TRUE(v < 1e-6 || v > 360 - 1e-6) << v;
}

TEST(CliChannels, RefusesWhatItCannotDo) {
    EXPECT_NE(run("channels encode --channels 33").status, 0);     // not built for 33
    EXPECT_NE(run("channels encode --basis triangle").status, 0);  // unknown basis
    EXPECT_EQ(run("channels encode --lo 1 --hi 1", "0\n").status, 2);
    EXPECT_NE(run("channels bias").status, 0);  // --out is required
}

TEST(CliChannels, BiasWritesCsvAndPngAndReportsEveryPair) {
    const auto dir =
        std::filesystem::temp_directory_path() / ("solar_bias_" + std::to_string(::getpid()));
    const CliRun r = run("channels bias --points 201 --repeats 5 --json --out " + dir.string());
    ASSERT_EQ(r.status, 0);
    const json j = lines(r.out).at(0);
    EXPECT_LE(j["pairs"]["cos2 / local"]["max_abs_bias_spacings"].get<double>(), 1e-6);
    EXPECT_GT(j["pairs"]["bspline / bspline-peak"]["max_abs_bias_spacings"].get<double>(), 0.1);
    EXPECT_GT(j["pairs"]["cos2 / population"]["max_abs_bias_spacings"].get<double>(), 0.03);
    EXPECT_EQ(j["pairs"].size(), 10u);
    std::ifstream csv(dir / "bias.csv");
    std::string header;
    std::getline(csv, header);
    EXPECT_EQ(header, "basis,decoder,x,bias_spacings,noisy_bias_spacings,noisy_rmse_spacings");
    int rows = 0;
    for (std::string line; std::getline(csv, line);) ++rows;
    EXPECT_EQ(rows, 10 * 201);
    const cv::Mat png = cv::imread((dir / "bias.png").string());
    ASSERT_FALSE(png.empty());
    EXPECT_GT(png.cols, 500);
    std::filesystem::remove_all(dir);
}

TEST(CliExperiment, ForkKeepsBothBranchesWhereAveragingPeersFail) {
    const auto model = std::filesystem::temp_directory_path() /
                       ("solar_fork_" + std::to_string(::getpid()) + ".bin");
    const CliRun r = run("experiment fork --json --save-model " + model.string());
    ASSERT_EQ(r.status, 0);
    const json j = lines(r.out).at(0);
    EXPECT_GE(j["qhebb_mode_hit"].get<double>(), 0.99);
    EXPECT_GE(j["qhebb_prior_hit"].get<double>(), 0.99);
    EXPECT_LT(j["rtrees_mode_hit"].get<double>(), 0.2);
    EXPECT_LT(j["knn_mode_hit"].get<double>(), 0.2);

    const auto shown =
        std::filesystem::temp_directory_path() / ("solar_show_" + std::to_string(::getpid()));
    ASSERT_EQ(
        run("learner show " + model.string() + " --out " + shown.string() + " --inputs 3:1,4:0.5")
            .status,
        0);
    for (const char* png : {"linkage.png", "distribution.png"})
        EXPECT_FALSE(cv::imread((shown / png).string()).empty()) << png;
    EXPECT_EQ(run("learner show " + model.string() + " --out " + shown.string() + " --inputs 99:1")
                  .status,
              2);
    std::filesystem::remove_all(shown);

    const CliRun info = run("model info --json " + model.string());
    EXPECT_EQ(info.status, 0);
    const json ij = lines(info.out).at(0);
    EXPECT_EQ(ij["status"], "ok");
    EXPECT_EQ(ij["inputs"], 15);
    EXPECT_EQ(ij["samples"], 5000);
    EXPECT_EQ(ij["divergence_power"], 1);  // how its inputs are weighed is part of the model
    // The drive app's model file holds two models, each looked at by --part. Built here behind
    // the pair header ("SDRV", u16 1, u16 0, u32 a, u32 b) from this model and a damaged copy,
    // so the parts can be told apart.
    {
        std::ifstream in(model, std::ios::binary);
        const std::string blob((std::istreambuf_iterator<char>(in)),
                               std::istreambuf_iterator<char>());
        std::string damaged = blob;
        damaged[300] = static_cast<char>(damaged[300] ^ 0x7f);
        const auto pair = std::filesystem::temp_directory_path() /
                          ("solar_pair_" + std::to_string(::getpid()) + ".model");
        auto write_pair = [&](std::uint16_t version) {
            std::ofstream out(pair, std::ios::binary);
            const auto n = static_cast<std::uint32_t>(blob.size());
            const std::uint16_t zero = 0;
            out.write("SDRV", 4);
            out.write(reinterpret_cast<const char*>(&version), 2);
            out.write(reinterpret_cast<const char*>(&zero), 2);
            out.write(reinterpret_cast<const char*>(&n), 4);
            out.write(reinterpret_cast<const char*>(&n), 4);
            out << blob << damaged;
        };
        write_pair(1);
        const CliRun steer = run("model info --json " + pair.string());  // steer by default
        EXPECT_EQ(steer.status, 0);
        EXPECT_EQ(lines(steer.out).at(0)["samples"], 5000);
        const CliRun throttle = run("model info --json --part throttle " + pair.string());
        EXPECT_EQ(throttle.status, 1);
        EXPECT_EQ(lines(throttle.out).at(0)["status"], "bad_checksum");
        EXPECT_EQ(run("model info --part brake " + pair.string()).status, 2);
        EXPECT_EQ(run("model info --part steer " + model.string()).status, 2);  // not a pair
        EXPECT_EQ(
            run("learner show " + pair.string() + " --part steer --out " + shown.string()).status,
            0);
        std::filesystem::remove_all(shown);
        write_pair(7);  // a version this build does not read: refused, not taken for a model
        EXPECT_EQ(run("model info " + pair.string()).status, 1);
        std::filesystem::remove(pair);
    }
    // One flipped byte: refused, with the reason, exit 1.
    {
        std::fstream f(model, std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(300);
        f.put('\x7f');
    }
    const CliRun bad = run("model info --json " + model.string());
    EXPECT_EQ(bad.status, 1);
    EXPECT_EQ(lines(bad.out).at(0)["status"], "bad_checksum");
    std::filesystem::remove(model);
    EXPECT_EQ(run("model info /nonexistent/model.bin").status, 2);
}

// `solar sim render` writes each PNG as the camera saw it: read back (OpenCV reads BGR), its
// pixels are the simulated camera's RGB frame, channel for channel (they were swapped before).
TEST(CliSim, RenderedPngsHoldTheCamerasColours) {
    const auto dir =
        std::filesystem::temp_directory_path() / ("solar_cli_render_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    const CliRun r =
        run("sim render --scenario loop --seconds 0.1 --every 1 --out " + dir.string());
    ASSERT_EQ(r.status, 0) << r.out;
    const cv::Mat png = cv::imread((dir / "frame_00001.png").string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(png.empty());
    // The same world in-process: the same seed renders bit-identical frames.
    std::string error;
    auto sc = solar::host_sim::load_scenario(solar::host_sim::resolve_scenario("loop"), error);
    ASSERT_TRUE(sc) << error;
    ASSERT_TRUE(sc->camera.rgb);
    solar::host_sim::HostSimBoard::Devices d(std::move(*sc), dir.string(), true);
    std::optional<solar::hal::Frame> f;
    while (!(f = d.camera.try_latest())) solar::host_sim::step_manual(d);
    ASSERT_EQ(f->sequence, 1u);
    const cv::Mat cam(f->height, f->width, CV_8UC3, const_cast<std::uint8_t*>(f->data),
                      static_cast<std::size_t>(f->stride_bytes));
    cv::Mat png_rgb;
    cv::cvtColor(png, png_rgb, cv::COLOR_BGR2RGB);
    ASSERT_EQ(png_rgb.size(), cam.size());
    EXPECT_EQ(cv::norm(png_rgb, cam, cv::NORM_INF), 0.0);
    std::filesystem::remove_all(dir);
}

}  // namespace
