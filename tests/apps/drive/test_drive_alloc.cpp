// Zero heap allocations across 10^4 steps of the drive loop after start-up (teaching, the
// hand-over, autonomous driving, telemetry, CAN commands and periodic model saves included).
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "drive_fixture.hpp"

namespace solar::drive::test {
namespace {

TEST(DriveLoopAlloc, NoAllocationOverTenThousandSteps) {
    Car car("loop", 120, 500);
    car.run_until(2);  // start-up: first frames, arming
    std::uint64_t saves_before = car.loop->counters().saves;
    std::size_t allocations = 0;
    Mode seen_auto = Mode::kDisarmed;
    std::uint8_t counter = 0;
    for (int i = 0; i < 10'000; ++i) {
        if (i % 3 == 0) {
            can::Command c;
            c.route = can::RoutePrior::kLeft;
            c.counter = counter++ & 15;
            car.dev->can.inject(can::pack(c));
        }
        solar::test::AllocationScope scope;
        const StepRecord r = car.loop->step();
        allocations += scope.count();
        if (r.mode == Mode::kAutoFull) seen_auto = r.mode;
    }
    EXPECT_EQ(allocations, 0u);
    EXPECT_EQ(seen_auto, Mode::kAutoFull);  // both teaching and driving were covered
    EXPECT_GT(car.loop->counters().saves, saves_before);
    EXPECT_GT(car.loop->counters().lessons, 1000u);
    // The counter works: a vector does allocate.
    solar::test::AllocationScope check;
    std::vector<int> v(10);
    EXPECT_GE(check.count(), 1u);
}

}  // namespace
}  // namespace solar::drive::test
