// Drive logs: a recorded session replays through `solar replay` to the same learner (the
// replayed steering equals what the car computed), with the index and without it.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "drive/drive_log.hpp"
#include "drive_fixture.hpp"

namespace solar::drive::test {
namespace {

nlohmann::json replay(const std::string& stem, int& rc) {
    const std::string cmd = std::string(SOLAR_CLI) + " replay --json --quiet " + stem;
    FILE* p = popen(cmd.c_str(), "r");
    std::string out;
    char buf[4096];
    while (p && std::fgets(buf, sizeof buf, p)) out += buf;
    rc = p ? pclose(p) : -1;
    return nlohmann::json::parse(out, nullptr, false);
}

// The loop, 10 s taught and 5 s driven, recorded to DIR/drive.
dh::SessionOptions recorded_loop(const std::string& dir) {
    dh::SessionOptions o;
    o.scenario = "loop";
    o.teach_s = 10;
    o.auto_s = 5;
    o.storage_dir = dir + "/storage";
    o.record = dir + "/drive";
    o.trace = false;
    return o;
}

TEST(DriveLog, RecordedSessionReplaysToTheSameLearner) {
    const std::string dir = temp_dir("log");
    const dh::SessionOptions o = recorded_loop(dir);
    const dh::SessionResult r = dh::run_session(o, brain());
    ASSERT_TRUE(r.error.empty()) << r.error;
    ASSERT_TRUE(std::filesystem::exists(dir + "/drive.sidx"));
    EXPECT_EQ(std::filesystem::file_size(dir + "/drive.slog"), r.log_bytes);

    int rc = -1;
    const auto j = replay(o.record, rc);
    ASSERT_FALSE(j.is_discarded());
    EXPECT_EQ(rc, 0);
    EXPECT_EQ(j["lessons"].get<std::uint64_t>(), r.lessons);
    EXPECT_GE(j["frames"].get<int>(), 14 * 30);
    EXPECT_GT(j["autonomous_steps"].get<int>(), 100);
    EXPECT_GT(j["can_frames"].get<int>(), 2 * 14 * 30);  // telemetry and status every step
    // The same learner, bit for bit, over every autonomous step it predicted (a replay that
    // predicts nothing reports 0 error too: the count proves it compared).
    EXPECT_GT(j["autonomous_predictions"].get<int>(), 100);
    EXPECT_EQ(j["vs_car_rmse"].get<double>(), 0.0);
    // Prequential steering error on the person's lessons, 10 s of teaching: measured 0.043;
    // ridge regression on the same features after 60 s reaches 0.051 (README).
    EXPECT_GT(j["lesson_predictions"].get<int>(), 250);
    EXPECT_LT(j["lesson_rmse"].get<double>(), 0.06);

    // Without its index the log is walked record by record, to the same result.
    std::filesystem::remove(dir + "/drive.sidx");
    const auto k = replay(o.record + ".slog", rc);
    ASSERT_FALSE(k.is_discarded());
    EXPECT_EQ(k["records"], j["records"]);
    EXPECT_EQ(k["vs_car_rmse"], j["vs_car_rmse"]);
    EXPECT_EQ(k["autonomous_predictions"], j["autonomous_predictions"]);
}

// `solar fxcompare --log`: the same recorded frames through the float and the fixed-point
// features and learner; they decode the same strongest mode, and there is no closed loop.
TEST(DriveLog, FxcompareRunsTheFloatAndTheFixedLearnerOverALog) {
    const std::string dir = temp_dir("fxlog");
    const dh::SessionOptions o = recorded_loop(dir);
    const dh::SessionResult r = dh::run_session(o, brain());
    ASSERT_TRUE(r.error.empty()) << r.error;
    const std::string cmd = std::string(SOLAR_CLI) +
                            " fxcompare --json --callgrind-frames 0 --log " + o.record + " --out " +
                            dir + "/fx";
    FILE* p = popen(cmd.c_str(), "r");
    std::string out;
    char buf[4096];
    while (p && std::fgets(buf, sizeof buf, p)) out += buf;
    const int rc = p ? pclose(p) : -1;
    EXPECT_EQ(rc, 0);
    const auto j = nlohmann::json::parse(out, nullptr, false);
    ASSERT_FALSE(j.is_discarded()) << out;
    EXPECT_EQ(j["lessons"].get<std::uint64_t>(), r.lessons);
    EXPECT_GE(j["views"].get<int>(), 14 * 30);
    EXPECT_GT(j["frames_compared"].get<int>(), 100);
    // The strongest mode agreed on every view (measured; asserted at the 0.995). The
    // decoded steering differs by 0.004 spacings
    // on average (measured); every difference over 0.1 spacings (5 of 442 views, at most 0.21)
    // came after the first one to ten lessons, so this short log's p99 is 0.13 (the 60 s
    // loop's is 0.005: ClosedLoop in tests/tools).
    EXPECT_GE(j["mode_agreement"].get<double>(), 0.995);
    EXPECT_LE(j["steer_diff_mean_spacings"].get<double>(), 0.01);
    EXPECT_LE(j["feature_code_diff_max"].get<double>(), 3e-4);
    EXPECT_TRUE(j["autonomy_float_pct"].is_null());
    EXPECT_TRUE(j["autonomy_fixed_pct"].is_null());
    EXPECT_EQ(j["linkage_bytes_fixed"].get<double>() * 4, j["linkage_bytes_float"].get<double>());
    EXPECT_TRUE(std::filesystem::exists(dir + "/fx/report.md"));
}

TEST(DriveLog, ReplayRefusesWhatIsNotADriveLog) {
    const std::string dir = temp_dir("notlog");
    {
        std::FILE* f = std::fopen((dir + "/x.slog").c_str(), "wb");
        std::fputs("hello", f);
        std::fclose(f);
    }
    int rc = 0;
    const std::string cmd = std::string(SOLAR_CLI) + " replay " + dir + "/x 2>&1";
    FILE* p = popen(cmd.c_str(), "r");
    std::string out;
    char buf[512];
    while (std::fgets(buf, sizeof buf, p)) out += buf;
    rc = pclose(p);
    EXPECT_NE(rc, 0);
    EXPECT_NE(out.find("not a drive log"), std::string::npos) << out;
}

}  // namespace
}  // namespace solar::drive::test
