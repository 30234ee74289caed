// Closed loop on host_sim (label sim): teach for 60 s, then laps with the person watching.
#include <gtest/gtest.h>

#include "drive_fixture.hpp"

namespace solar::drive::test {
namespace {

TEST(ClosedLoop, LoopTenLapsAfterSixtySecondsOfTeaching) {
    dh::SessionOptions o;
    o.scenario = "loop";
    o.teach_s = 60;
    o.laps = 10;
    o.storage_dir = temp_dir("closed-loop");
    o.trace = false;
    const dh::SessionResult r = dh::run_session(o, brain());
    ASSERT_TRUE(r.error.empty()) << r.error;
    EXPECT_GE(r.laps, 10);
    EXPECT_GE(r.autonomy_pct, 99.0);
    EXPECT_LE(r.mean_abs_offset_m, 0.15 * r.road_width_m);
    EXPECT_EQ(r.offroad_s, 0.0);
    EXPECT_GT(r.lessons, 1000u);
    EXPECT_LT(r.supervision_flag_pct, 5.0);  // on a road it knows, it does not ask for help
}

TEST(ClosedLoop, PersonFollowingStaysInTheDistanceBand) {
    dh::SessionOptions o;
    o.scenario = "person";
    o.teach_s = 60;
    o.auto_s = 180;
    o.storage_dir = temp_dir("closed-person");
    o.trace = false;
    const dh::SessionResult r = dh::run_session(o, brain());
    ASSERT_TRUE(r.error.empty()) << r.error;
    EXPECT_TRUE(r.follows);
    EXPECT_GE(r.auto_s, 179.0);
    EXPECT_GE(r.follow_in_band_pct, 90.0);
}

}  // namespace
}  // namespace solar::drive::test
