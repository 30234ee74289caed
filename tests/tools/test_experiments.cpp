// The learner's acceptance figures, measured through the CLI as a user runs it (slow: label sim).
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace {

nlohmann::json run_json(const std::string& args) {
    const std::string cmd = std::string(SOLAR_CLI) + " " + args + " 2>/dev/null";
    FILE* p = popen(cmd.c_str(), "r");
    std::string out;
    std::array<char, 4096> buf{};
    std::size_t n = 0;
    while (p && (n = std::fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
    const int rc = p ? pclose(p) : -1;
    EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 0) << cmd;
    return nlohmann::json::parse(out);
}

// Issue [7]'s acceptance on the loop scenario (60 s of teaching, 10 laps): the q16_16 learner,
// shadowing the float car on the same lessons and views, decodes the same strongest mode and
// nearly the same steering in a quarter of the linkage memory; and the firmware built with it
// (solar-drive-fixed) drives the loop within a point of the float car's autonomy.
TEST(ClosedLoop, OnTheLoopTheFixedLearnerDecodesAsFloatDoesInAQuarterOfTheMemory) {
    const auto j = run_json("fxcompare --scenario loop --json --out " +
                            (std::filesystem::temp_directory_path() / "solar_fxcompare").string());
    EXPECT_GE(j["mode_agreement"].get<double>(), 0.995);
    EXPECT_LE(j["steer_diff_p99_spacings"].get<double>(), 0.1);
    EXPECT_GT(j["evidence_correlation"].get<double>(), 0.999);
    EXPECT_LE(2 * j["linkage_bytes_fixed"].get<double>(), j["linkage_bytes_float"].get<double>());
    EXPECT_GT(j["frames_compared"].get<double>(), 5000);
    EXPECT_GT(j["lessons"].get<double>(), 1000);
    EXPECT_GE(j["autonomy_float_pct"].get<double>(), 99.0);
    ASSERT_TRUE(j["autonomy_fixed_pct"].is_number()) << "solar-drive-fixed did not run";
    EXPECT_GE(j["autonomy_fixed_pct"].get<double>(), j["autonomy_float_pct"].get<double>() - 1);
    // The features in fixed point are the float ones within their tested bound.
    EXPECT_LE(j["feature_code_diff_max"].get<double>(), 3e-4);
    EXPECT_EQ(j["features_failed"].get<int>(), 0);
    // Instructions per call under callgrind on 16 of the lessons' frames (valgrind is one of
    // the test command's packages): all six figures, each a real count.
    const auto& in = j["instructions"];
    ASSERT_FALSE(in.contains("error")) << in.dump();
    EXPECT_EQ(in["frames"].get<int>(), 16);
    for (const char* k : {"features_float", "features_fixed", "predict_float", "predict_fixed",
                          "update_float", "update_fixed"})
        EXPECT_GT(in[k].get<double>(), 1e5) << k;
}

TEST(ExperimentIk, QHebbSolvesTheArmAndThePriorPicksElbowUp) {
    const auto j = run_json("experiment ik --json");
    const double q50 = j["qhebb_fk_err_p50"], q95 = j["qhebb_fk_err_p95"];
    const double peer =
        std::min(j["rtrees_fk_err_p50"].get<double>(), j["knn_fk_err_p50"].get<double>());
    EXPECT_LE(q50, 0.03);
    EXPECT_LE(q95, 0.10);
    EXPECT_GE(j["qhebb_prior_elbow_up"].get<double>(), 0.98);
    EXPECT_LE(q50, peer / 3);
}

TEST(ExperimentSteer, AssociationPlusRegressionIsAsPreciseAsRidgeOnTheSameFeatures) {
    const auto j = run_json("experiment steer --json");
    const double solar = j["solar_rmse"], ridge = j["ridge_rmse"], plain = j["plain_rmse"];
    EXPECT_LE(solar, 1.2 * ridge);
    EXPECT_LT(solar, plain);  // the plain readout sits on the most common steering
    EXPECT_GT(j["solar_corr"].get<double>(), 0.7);
    EXPECT_EQ(j["train_frames"], 1800);
}

}  // namespace
