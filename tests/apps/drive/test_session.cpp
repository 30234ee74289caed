// Whole drive sessions on host_sim: the same options give the same session bit for bit (the
// learner in the loop included); another world seed gives another world.
#include <gtest/gtest.h>

#include "drive_fixture.hpp"

namespace solar::drive::test {
namespace {

dh::SessionResult short_session(std::optional<unsigned long long> seed, const std::string& tag) {
    dh::SessionOptions o;
    o.scenario = "obstacle";
    o.teach_s = 8;
    o.auto_s = 6;
    o.seed = seed;
    o.storage_dir = temp_dir(tag);
    return dh::run_session(o, brain());
}

std::vector<float> linkage_now() {
    return {brain().steer.raw().begin(), brain().steer.raw().end()};
}

TEST(Session, TheSameOptionsGiveTheSameSessionBitForBit) {
    const dh::SessionResult a = short_session(std::nullopt, "det-a");
    ASSERT_TRUE(a.error.empty()) << a.error;
    const std::vector<float> la = linkage_now();
    const dh::SessionResult b = short_session(std::nullopt, "det-b");
    ASSERT_TRUE(b.error.empty()) << b.error;
    EXPECT_EQ(linkage_now(), la);
    ASSERT_EQ(a.trace.size(), b.trace.size());
    ASSERT_GT(a.trace.size(), 300u);
    int autonomous = 0;
    for (std::size_t i = 0; i < a.trace.size(); ++i) {
        EXPECT_EQ(a.trace[i].pose.x_m, b.trace[i].pose.x_m) << i;
        EXPECT_EQ(a.trace[i].pose.y_m, b.trace[i].pose.y_m) << i;
        EXPECT_EQ(a.trace[i].out_steer, b.trace[i].out_steer) << i;
        EXPECT_EQ(a.trace[i].mode, b.trace[i].mode) << i;
        autonomous += a.trace[i].mode == Mode::kAutoFull ? 1 : 0;
    }
    EXPECT_GT(autonomous, 50);  // the learner drove in both, and drove alike
    EXPECT_EQ(a.lessons, b.lessons);
}

TEST(Session, AnotherWorldSeedGivesAnotherWorld) {
    const dh::SessionResult a = short_session(1, "seed-1");
    const std::vector<float> la = linkage_now();
    const dh::SessionResult b = short_session(2, "seed-2");
    ASSERT_TRUE(a.error.empty() && b.error.empty());
    EXPECT_NE(linkage_now(), la);  // other textures and noise: other features, other lessons
    ASSERT_FALSE(a.trace.empty() || b.trace.empty());
    int differ = 0;
    for (std::size_t i = 0; i < std::min(a.trace.size(), b.trace.size()); ++i)
        differ += a.trace[i].stick_steer != b.trace[i].stick_steer ? 1 : 0;
    EXPECT_GT(differ, 100);  // the person's noise and reactions differ too
}

}  // namespace
}  // namespace solar::drive::test
