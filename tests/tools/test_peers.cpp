// `solar bench peers --tiny` as a user runs it: the dataset recorded with its multimodal frames
// marked in the log index, every peer trained and scored on it, the report written (slow: sim).
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <string>
#include <vector>

#include "solar/peers_score.hpp"

#include "cli_run.hpp"

namespace {

namespace fs = std::filesystem;

using solar::test::read_json;
int run(const std::string& args) {
    return solar::test::run_cli(args);
}

// Index entries of one record type in NAME.sidx (drive log format, apps/drive/README.md).
std::size_t index_entries(const fs::path& sidx, std::uint32_t type) {
    std::ifstream f(sidx, std::ios::binary);
    std::array<char, 16> header{};
    f.read(header.data(), header.size());
    EXPECT_EQ(std::string(header.data(), 4), "SIDX");
    std::array<char, 24> e{};
    std::size_t n = 0;
    while (f.read(e.data(), e.size())) {
        std::uint32_t t = 0;
        std::memcpy(&t, e.data() + 16, 4);
        n += t == type ? 1 : 0;
    }
    return n;
}

// One run (a minute and a half) checked twice over: the dataset, then the report.
void check_dataset(const fs::path& out) {
    const auto ds = read_json(out / "dataset" / "dataset.json");
    ASSERT_EQ(ds["logs"].size(), 4u);  // fork and obstacle, train and test each
    std::set<unsigned long long> train_seeds, test_seeds;
    for (const auto& l : ds["logs"]) {
        const auto n = l["multimodal_frames"].get<std::size_t>();
        EXPECT_GT(n, 30u) << l.dump();
        EXPECT_GT(l["frames"].get<std::size_t>(), 150u) << l.dump();
        // One segment record (type 4) in the index per multimodal frame.
        EXPECT_EQ(index_entries(out / "dataset" / (l["log"].get<std::string>() + ".sidx"), 4), n);
        // The person, 0.1 s late and a little noisy, mostly steers one of the right ways.
        EXPECT_GE(l["person_valid_share"].get<double>(), 0.75) << l.dump();
        (l["role"] == "train" ? train_seeds : test_seeds)
            .insert(l["seed"].get<unsigned long long>());
    }
    for (const auto s : test_seeds) EXPECT_EQ(train_seeds.count(s), 0u) << "a test seed trains";
    // The logs stay drive logs: replay reads one (skipping the segments).
    EXPECT_EQ(run("replay --quiet " + (out / "dataset" / "fork_train").string()), 0);
}

void check_report(const fs::path& out) {
    const auto j = read_json(out / "report.json");
    EXPECT_GT(j["dataset"]["test_multimodal_frames"].get<std::size_t>(), 50u);
    std::set<std::string> names;
    for (const auto& m : j["methods"]) {
        const std::string name = m["name"];
        names.insert(name);
        ASSERT_TRUE(m["present"].get<bool>()) << name;
        const double rmse = m["unimodal_rmse"], valid = m["multimodal_valid"];
        EXPECT_TRUE(std::isfinite(rmse) && rmse > 0 && rmse < 1) << name;
        EXPECT_TRUE(valid >= 0 && valid <= 1) << name;
        const auto& vi = m["multimodal_valid_interval"];
        EXPECT_TRUE(0 <= vi[0] && vi[0] <= valid && valid <= vi[1] && vi[1] <= 1) << name;
        if (name != "qhebb") {  // qHebb's lead over it, on the same draws
            const double lead = m["qhebb_lead_multimodal_valid"];
            const auto& li = m["qhebb_lead_multimodal_valid_interval"];
            EXPECT_TRUE(-1 <= li[0] && li[0] <= lead && lead <= li[1] && li[1] <= 1) << name;
        }
        EXPECT_GT(m["train_s"].get<double>(), 0) << name;
        EXPECT_GT(m["predict_us"].get<double>(), 0) << name;
        EXPECT_GT(m["model_bytes"].get<double>(), 0) << name;
        if (m["kind"] == "online") {
            EXPECT_GT(m["frame_us"].get<double>(), 0) << name;
        }
        // Per scenario: the tiny dataset's two, whose frames make up the pooled figures.
        std::size_t unimodal = 0, multimodal = 0;
        double squared = 0, valid_frames = 0;
        std::set<std::string> scenarios;
        for (const auto& [scenario, sc] : m["scenarios"].items()) {
            scenarios.insert(scenario);
            const auto n = sc["unimodal_frames"].get<std::size_t>();
            unimodal += n, multimodal += sc["multimodal_frames"].get<std::size_t>();
            squared += static_cast<double>(n) * std::pow(sc["unimodal_rmse"].get<double>(), 2);
            valid_frames += static_cast<double>(sc["multimodal_frames"].get<std::size_t>()) *
                            sc["multimodal_valid"].get<double>();
        }
        EXPECT_EQ(scenarios, (std::set<std::string>{"fork", "obstacle"})) << name;
        EXPECT_EQ(unimodal + multimodal, j["dataset"]["test_frames"].get<std::size_t>()) << name;
        EXPECT_NEAR(std::sqrt(squared / static_cast<double>(unimodal)), rmse, 1e-9) << name;
        EXPECT_NEAR(valid_frames / static_cast<double>(multimodal), valid, 1e-9) << name;
    }
    EXPECT_EQ(names, (std::set<std::string>{"qhebb", "ridge", "rtrees", "knearest", "ann_mlp",
                                            "cnn_offline", "cnn_online"}));
    for (const char* k : {"qhebb_frame_us", "cnn_frame_us", "qhebb_update_bandwidth_ratio",
                          "qhebb_multimodal_valid", "best_peer_multimodal_valid",
                          "qhebb_unimodal_rmse", "best_peer_unimodal_rmse"})
        EXPECT_GT(j[k].get<double>(), 0) << k;
    // qHebb's lead over the best peer, and its interval over the test's passes.
    EXPECT_GT(j["dataset"]["test_multimodal_passes"].get<std::size_t>(), 1u);
    const double lead = j["qhebb_lead_multimodal_valid"];
    EXPECT_NEAR(
        lead,
        j["qhebb_multimodal_valid"].get<double>() - j["best_peer_multimodal_valid"].get<double>(),
        1e-12);
    const auto& li = j["qhebb_lead_multimodal_valid_interval"];
    EXPECT_TRUE(-1 <= li[0] && li[0] <= lead && lead <= li[1] && li[1] <= 1) << li.dump();
    // The cost curve: every method at both sizes, measured.
    std::map<std::string, std::vector<double>> cost;
    for (const auto& p : j["cost_curve"]) {
        EXPECT_FALSE(p["extrapolated"].get<bool>()) << p.dump();
        cost[p["method"]].push_back(p["train_s"]);
    }
    EXPECT_EQ(cost.size(), names.size());
    for (const auto& [name, t] : cost) {
        ASSERT_EQ(t.size(), 2u) << name;
        EXPECT_GT(t[0], 0) << name;
    }
    for (const char* png : {"cost.png", "accuracy.png"})
        EXPECT_FALSE(cv::imread((out / png).string()).empty()) << png;
    std::ifstream md(out / "report.md");
    const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("| cnn_online | online |"), std::string::npos);
    EXPECT_NE(text.find("| method | fork | obstacle |"), std::string::npos);
}

TEST(PeersTiny, RecordsTheDatasetThenTrainsScoresAndReportsEveryPeer) {
    const fs::path out = fs::temp_directory_path() / "solar_peers_tiny";
    fs::remove_all(out);
    ASSERT_EQ(run("bench peers --tiny --no-progress --out " + out.string()), 0);
    check_dataset(out);
    check_report(out);
    fs::remove_all(out);
}

// The scoring rule: valid within 0.1 of a right value; the average of two branches is not; a
// frame whose right values lie within 0.2 of each other is scored by its error instead.
TEST(PeersScore, TheAverageOfTwoBranchesIsNotValid) {
    using solar::cli::ScoredFrame;
    const std::vector<ScoredFrame> frames{
        {0.3f, 1, 2, {0.4f, -0.4f, 0.f}},   // a fork: left 0.4, right -0.4; the person went left
        {-0.5f, 2, 2, {0.5f, -0.5f, 0.f}},  // an obstacle: either side
        {0.1f, 1, 2, {0.15f, 0.05f, 0.f}},  // the fork still ahead: its ways 0.1 apart
        {0.2f, 0, 0, {}},                   // a plain road
    };
    // The first takes the right branch (valid), the second the middle (invalid), the third is
    // 0.1 off the person, the last 0.2 off.
    const std::vector<float> p{-0.35f, 0.f, 0.2f, 0.f};
    const auto s = solar::cli::score(frames, p);
    EXPECT_EQ(s.multimodal, 2u);
    EXPECT_EQ(s.fork, 1u);
    EXPECT_EQ(s.obstacle, 1u);
    EXPECT_DOUBLE_EQ(s.fork_valid, 1.0);
    EXPECT_DOUBLE_EQ(s.obstacle_valid, 0.0);
    EXPECT_DOUBLE_EQ(s.multimodal_valid, 0.5);
    EXPECT_EQ(s.unimodal, 2u);
    EXPECT_NEAR(s.unimodal_rmse, std::sqrt((0.01 + 0.04) / 2), 1e-6);
    EXPECT_FALSE(solar::cli::valid(frames[1], 0.f));  // the average of the two sides
    EXPECT_TRUE(solar::cli::valid(frames[1], 0.41f));
}

// The multimodal frames' uncertainty comes from their passes: a pass is a run of multimodal
// frames in one log, and the bootstrap draws whole passes, so forty frames in four passes are
// as uncertain as four samples, not forty.
TEST(PeersScore, TheSharesIntervalIsBootstrappedOverPassesNotFrames) {
    using solar::cli::ScoredFrame;
    const ScoredFrame fork{0.4f, 1, 2, {0.4f, -0.4f, 0.f}, 0}, road{0.f, 0, 0, {}, 0};
    std::vector<ScoredFrame> frames;
    std::vector<float> p;
    // Four passes of ten frames, taken on the right side in the first two only. The third
    // follows the second directly but in another log.
    for (int pass = 0; pass < 4; ++pass) {
        if (pass != 2) frames.push_back(road), p.push_back(0.f);
        for (int i = 0; i < 10; ++i) {
            ScoredFrame f = fork;
            f.log = pass >= 2 ? 1 : 0;
            frames.push_back(f);
            p.push_back(pass < 2 ? 0.4f : 0.f);
        }
    }
    const auto by_pass = solar::cli::passes(frames);
    ASSERT_EQ(by_pass.size(), 4u);
    for (const auto& b : by_pass) EXPECT_EQ(b.size(), 10u);
    EXPECT_EQ(by_pass[2].front(), 22u);  // the first frame of the other log
    const auto valid_at = [&](std::size_t k) {
        return solar::cli::valid(frames[k], p[k]) ? 1. : 0.;
    };
    EXPECT_DOUBLE_EQ(solar::cli::score(frames, p).multimodal_valid, 0.5);
    // Four passes drawn: a mean of 0.25 or less has probability 5/16, 0.75 or more 5/16, so
    // the middle half of the draws spans 0.25-0.75 (frames drawn singly would give 0.45-0.55).
    const auto half = solar::cli::bootstrap_over_passes(by_pass, valid_at, 2000, 1, 0.5);
    ASSERT_TRUE(half);
    EXPECT_DOUBLE_EQ(half->lo, 0.25);
    EXPECT_DOUBLE_EQ(half->hi, 0.75);
    // A method right on every frame is sure.
    const auto all = solar::cli::bootstrap_over_passes(by_pass, [](std::size_t) { return 1.; });
    ASSERT_TRUE(all);
    EXPECT_DOUBLE_EQ(all->lo, 1.0);
    EXPECT_DOUBLE_EQ(all->hi, 1.0);
    // A paired lead: against another method that also fails the first pass, qHebb is never
    // behind on a draw (the two methods' own 10th-90th percentiles, 0.25-0.75 and 0-0.5, would
    // allow -0.25). The lead is a quarter for each time the first pass is drawn: none in 32 %
    // of the draws, at most once in 74 %, at most twice in 95 %, so its 10th-90th percentiles
    // are 0 and 0.5.
    const auto other_at = [&](std::size_t k) {
        return by_pass[0].front() <= k && k <= by_pass[0].back() ? 0. : valid_at(k);
    };
    const auto lead = solar::cli::bootstrap_over_passes(
        by_pass, [&](std::size_t k) { return valid_at(k) - other_at(k); }, 2000, 1, 0.8);
    ASSERT_TRUE(lead);
    EXPECT_DOUBLE_EQ(lead->lo, 0.0);
    EXPECT_DOUBLE_EQ(lead->hi, 0.5);
    // No passes, no draws or a level outside 0..1: no interval.
    EXPECT_FALSE(solar::cli::bootstrap_over_passes({}, valid_at));
    EXPECT_FALSE(solar::cli::bootstrap_over_passes(by_pass, valid_at, 0));
    EXPECT_FALSE(solar::cli::bootstrap_over_passes(by_pass, valid_at, 2000, 1, 1.5));
    EXPECT_FALSE(solar::cli::bootstrap_over_passes(by_pass, valid_at, 2000, 1, -0.1));
}

// The share of a draw pools its frames, as the score does: a long pass weighs more than a
// short one.
TEST(PeersScore, ABootstrapDrawPoolsItsPassesFrames) {
    // Two passes: 30 frames all right, 10 all wrong. A draw of both, in either order, is 0.75
    // (the mean of the passes' shares would be 0.5): half the draws, between a quarter of 0s
    // and a quarter of 1s.
    std::vector<std::vector<std::size_t>> by_pass(2);
    for (std::size_t k = 0; k < 40; ++k) by_pass[k < 30 ? 0 : 1].push_back(k);
    const auto i = solar::cli::bootstrap_over_passes(
        by_pass, [](std::size_t k) { return k < 30 ? 1. : 0.; }, 2000, 1, 0.4);
    ASSERT_TRUE(i);
    EXPECT_DOUBLE_EQ(i->lo, 0.75);
    EXPECT_DOUBLE_EQ(i->hi, 0.75);
}

TEST(Peers, BadArgumentsAreRefusedWithAReason) {
    EXPECT_NE(run("bench peers"), 0);  // --out is required
    EXPECT_NE(run("bench peers --out /tmp/solar_peers_bad --dataset /nonexistent"), 0);
    EXPECT_NE(run("bench peers --out /tmp/solar_peers_bad --epochs 0"), 0);
    fs::remove_all("/tmp/solar_peers_bad");
}

}  // namespace
