// Zero heap allocations across 10^4 steps of the drive loop after start-up (also following a
// person by the tracked box): teaching, the
// hand-over, autonomous driving and the safety driver's overrides, CAN commands with every
// route prior, speed limits and feedback, a failsafe, a CAN disarm and re-arming through the
// switch, telemetry, drive log recording and periodic model saves; with Eigen's own malloc check
// switched on as well (it asserts only where eigen_assert is compiled in: the host-asan Debug
// build).
#include <gtest/gtest.h>

#include <malloc.h>
#include <cstdlib>

#include "alloc_counter.hpp"
#include "drive/drive_log.hpp"
#include "harsh_board.hpp"

namespace solar::drive::test {
namespace {

Follower g_follower;  // 1.2 MB of tracker: static storage, as on the car

void no_allocation_over_ten_thousand_steps(const std::string& scenario, bool follow = false) {
    // Handed over early (20 s of teaching): the car drives itself, and the safety driver takes
    // the stick (below) besides any override the car's errors bring.
    HarshCar car(
        scenario, {}, 20, temp_dir("harsh"), 30,
        [&](Settings& s) {
            if (!follow) return;
            s.follow.enabled = true;
            s.follow.start_box = {72, 6, 16, 31};  // where person.json's person stands at first
        },
        {}, follow ? &g_follower : nullptr);
    const std::string dir = temp_dir("alloc");
    log::Writer rec;
    const auto& cam = car.dev->sim.scenario().camera;
    ASSERT_TRUE(
        rec.open(dir + "/drive", {cam.width, cam.height, static_cast<std::uint8_t>(cam.rgb ? 3 : 1),
                                  car.settings.roi_top_row, car.dev->sim.frame_period_ns(),
                                  car.settings.steer_limit_rad, car.settings.max_speed_mps}));
    car.run_until(2);  // start-up: first frames, arming
    const std::uint64_t saves_before = car.loop->counters().saves;
    std::size_t allocations = 0;
    bool seen_auto = false, seen_override = false, seen_failsafe = false, rearmed = false;
    int stick_from = -1;  // the step the safety driver takes the stick at
    Mode last_mode = Mode::kDisarmed;
    int box_steered = 0;
    std::uint8_t counter = 0;
    constexpr can::RoutePrior kRoutes[] = {can::RoutePrior::kLeft, can::RoutePrior::kNone,
                                           can::RoutePrior::kRight, can::RoutePrior::kStraight};
    for (int i = 0; i < 10'000; ++i) {
        if (i % 3 == 0) {
            can::Command c;
            c.route = kRoutes[(i / 300) % 4];
            c.speed_limit_mps = i % 1000 < 500 ? 5.0 : (i % 1000 < 900 ? 1.0 : 0.0);
            if (i % 90 == 0) c.feedback = i % 180 == 0 ? can::Feedback::kGood : can::Feedback::kBad;
            if (i == 6030) c.arm = can::ArmRequest::kDisarm;  // leave the failsafe
            if (i == 6102) c.arm = can::ArmRequest::kArm, c.mode = can::ModeRequest::kAutoFull;
            c.counter = counter++ & 15;
            car.dev->can.inject(can::pack(c));
        }
        // The safety driver takes the stick for a second, whether or not the car errs there: at
        // the first step from 4100 on (5 m/s allowed) that the car drives itself (a failsafe
        // before it holds until the re-arming below), an override at once.
        if (stick_from < 0 && i >= 4100 && last_mode == Mode::kAutoFull) {
            stick_from = i;
            car.faults.steer_stick_us = 1250;
        }
        if (stick_from >= 0 && i == stick_from + 30) car.faults.steer_stick_us.reset();
        if (i == 6000) car.dev->sim.set_camera_stalled(true);  // a dead camera: failsafe
        if (i == 6010) car.dev->sim.set_camera_stalled(false);
        if (i == 6050) car.faults.mode_switch_us = 1000;  // the person re-arms: low, then auto
        if (i == 6060) car.faults.mode_switch_us.reset();
        solar::test::AllocationScope scope;
        Eigen::internal::set_is_malloc_allowed(false);
        const StepRecord r = car.loop->step();
        // Every tenth frame: the writer's path is the same, in a tenth of the disk (55 MB).
        if (r.have_frame && car.loop->frame() && i % 10 == 0) rec.frame(*car.loop->frame());
        rec.step(r);
        for (const hal::CanFrame& f : car.loop->can_received()) rec.can(f, false);
        for (const hal::CanFrame& f : car.loop->can_sent()) rec.can(f, true);
        Eigen::internal::set_is_malloc_allowed(true);
        allocations += scope.count();
        if (i == stick_from) {
            EXPECT_EQ(r.mode, Mode::kOverride) << "the stick taken in auto, at step " << i;
        }
        last_mode = r.mode;
        seen_auto |= r.mode == Mode::kAutoFull;
        seen_override |= r.mode == Mode::kOverride;
        seen_failsafe |= r.mode == Mode::kFailsafe;
        rearmed |= seen_failsafe && r.mode == Mode::kAutoFull;
        box_steered += r.followed ? 1 : 0;
    }
    EXPECT_EQ(allocations, 0u);
    EXPECT_GE(stick_from, 0) << "the car drove itself after step 4100";
    EXPECT_TRUE(rec.ok());
    // Every path was covered.
    EXPECT_TRUE(seen_auto);
    EXPECT_TRUE(seen_override);
    EXPECT_TRUE(seen_failsafe);
    EXPECT_TRUE(rearmed);
    EXPECT_GT(car.loop->counters().saves, saves_before);
    EXPECT_GT(car.loop->counters().lessons, 500u);  // 20 s of teaching and the overrides
    EXPECT_GT(car.loop->counters().reinforcements, 10u);
    EXPECT_GT(rec.bytes(), 1'000'000u);
    if (follow) {  // the box was tracked, taught and steered by during the counted steps
        EXPECT_GT(g_follower.lessons(), 100u);
        EXPECT_GT(box_steered, 1000);
    }
    rec.close();
}

TEST(DriveLoopAlloc, NoAllocationOverTenThousandSteps) {
    no_allocation_over_ten_thousand_steps("loop");  // the point-sampled renderer
}

// The camera-like renderer and its helper thread, on photographs: no heap per frame either.
TEST(DriveLoopAlloc, NoAllocationOverTenThousandStepsWithTheCameraLikeRenderer) {
    no_allocation_over_ten_thousand_steps("suite/s_bends");
}

// Person following by the tracked box (follow.hpp): its tracker and learners allocate nothing.
TEST(DriveLoopAlloc, NoAllocationOverTenThousandStepsFollowingThePersonByTheTrackedBox) {
    no_allocation_over_ten_thousand_steps("person", true);
}

// Kept where the optimiser cannot prove an allocation unused and drop it.
void* volatile g_keep = nullptr;

TEST(DriveLoopAlloc, TheCounterSeesEveryKindOfAllocation) {
    auto counted = [](auto allocate) {
        solar::test::AllocationScope scope;
        allocate();
        return scope.count();
    };
    EXPECT_EQ(counted([] { g_keep = new std::vector<int>(10); }), 2u);  // the vector and its data
    delete static_cast<std::vector<int>*>(g_keep);
    EXPECT_EQ(counted([] { g_keep = std::malloc(100); }), 1u);
    std::free(g_keep);
    EXPECT_EQ(counted([] { g_keep = std::calloc(4, 4); }), 1u);
    EXPECT_EQ(counted([] { g_keep = std::realloc(g_keep, 64); }), 1u);
    std::free(g_keep);
    EXPECT_EQ(counted([] { g_keep = std::aligned_alloc(64, 128); }), 1u);
    std::free(g_keep);
    EXPECT_EQ(counted([] { g_keep = memalign(64, 100); }), 1u);
    std::free(g_keep);
    EXPECT_EQ(counted([] {
                  void* p = nullptr;
                  if (posix_memalign(&p, 64, 100) == 0) g_keep = p;
              }),
              1u);
    std::free(g_keep);
}

}  // namespace
}  // namespace solar::drive::test
