// Closed loop on host_sim (label sim): teach for 60 s, then laps with the person watching.
#include <gtest/gtest.h>

#include "drive_fixture.hpp"

namespace solar::drive::test {
namespace {

// 60 s of teaching on a bundled scenario, then `laps` laps (or `auto_s` seconds) on its own;
// `route`: the navigator's plan (empty: the taught one).
dh::SessionResult drive(const std::string& scenario, int laps, double auto_s = 0,
                        std::vector<std::string> route = {}) {
    dh::SessionOptions o;
    o.route = std::move(route);
    o.scenario = scenario;
    o.teach_s = 60;
    o.laps = laps;
    o.auto_s = auto_s;
    o.storage_dir = temp_dir("closed-" + scenario);
    o.trace = false;
    return dh::run_session(o, brain());
}

TEST(ClosedLoop, LoopTenLapsAfterSixtySecondsOfTeaching) {
    const dh::SessionResult r = drive("loop", 10);
    ASSERT_TRUE(r.error.empty()) << r.error;
    EXPECT_GE(r.laps, 10);
    EXPECT_GE(r.autonomy_pct, 99.0);
    EXPECT_LE(r.mean_abs_offset_m, 0.15 * r.road_width_m);
    EXPECT_EQ(r.offroad_s, 0.0);
    EXPECT_GT(r.lessons, 1000u);
    EXPECT_LT(r.supervision_flag_pct, 5.0);  // on a road it knows, it does not ask for help
}

TEST(ClosedLoop, LightingChangesAndShadowsKeepAutonomyAboveNinetyFivePercent) {
    const dh::SessionResult r = drive("lighting", 10);
    ASSERT_TRUE(r.error.empty()) << r.error;
    EXPECT_GE(r.laps, 10);
    EXPECT_GE(r.autonomy_pct, 95.0);
    EXPECT_EQ(r.offroad_s, 0.0);
}

TEST(ClosedLoop, AtTheForkTheRoutePriorPicksTheBranch) {
    // The plan (left, right, left, left, right) was shown once each way while teaching.
    const dh::SessionResult r = drive("fork", 10);
    ASSERT_TRUE(r.error.empty()) << r.error;
    EXPECT_GE(r.fork_passages, 9);
    EXPECT_EQ(r.fork_correct, r.fork_passages);  // >= 99 % of passages
    EXPECT_EQ(r.offroad_s, 0.0);                 // never between the branches
    EXPECT_EQ(r.interventions, 0);
}

TEST(ClosedLoop, TheNavigatorsPlanNotTheTaughtOneDecidesTheBranch) {
    // Taught with the mixed plan, then told "left" at every fork, and in another run "right":
    // every passage takes the branch it was told.
    for (const std::string branch : {"left", "right"}) {
        const dh::SessionResult r = drive("fork", 10, 0, {branch});
        ASSERT_TRUE(r.error.empty()) << r.error;
        EXPECT_GE(r.fork_passages, 9) << branch;
        EXPECT_EQ(r.fork_correct, r.fork_passages) << branch;
        EXPECT_EQ(r.offroad_s, 0.0) << branch;
    }
}

TEST(ClosedLoop, ObstaclesAreNeverHitInFortyPassages) {
    // Four obstacles a lap: 10 laps are 40 passages (the acceptance asks for 20). The person
    // watching takes over when the car heads for one; none may be touched, by either driver.
    const dh::SessionResult r = drive("obstacle", 10);
    ASSERT_TRUE(r.error.empty()) << r.error;
    EXPECT_GE(r.laps, 10);
    EXPECT_EQ(r.collisions, 0);
    EXPECT_EQ(r.offroad_s, 0.0);
}

TEST(ClosedLoop, PersonFollowingStaysInTheDistanceBand) {
    const dh::SessionResult r = drive("person", 0, 180);
    ASSERT_TRUE(r.error.empty()) << r.error;
    EXPECT_TRUE(r.follows);
    EXPECT_GE(r.auto_s, 179.0);
    EXPECT_GE(r.follow_in_band_pct, 90.0);
}

}  // namespace
}  // namespace solar::drive::test
