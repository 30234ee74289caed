// Zero heap allocations across 1,000 tracked frames (counting hook + EIGEN_RUNTIME_NO_MALLOC).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <solar/track/df_tracker.hpp>

#include "alloc_counter.hpp"

namespace solar::track::test {
namespace {

DfTracker<> g_tracker;  // static storage, as on the car
std::array<std::uint8_t, 320 * 240> g_frame;

TEST(TrackNoAlloc, AThousandTrackedFramesAllocateNothing) {
    // A moving bright square with a gradient on a ramp background.
    auto draw = [](int n) {
        const int ox = 100 + static_cast<int>(60 * std::sin(n * 0.05)), oy = 90 + (n % 40);
        for (int y = 0; y < 240; ++y)
            for (int x = 0; x < 320; ++x) {
                const bool in = x >= ox && x < ox + 48 && y >= oy && y < oy + 48;
                g_frame[static_cast<std::size_t>(y * 320 + x)] =
                    static_cast<std::uint8_t>(in ? 150 + (x - ox) + (y - oy) / 2 : (x + y) / 3);
            }
    };
    draw(0);
    const features::ImageView view{g_frame.data(), 320, 240, 320, 1};
    ASSERT_EQ(g_tracker.init(view, {100, 90, 48, 48}), TrackStatus::kOk);
    Eigen::internal::set_is_malloc_allowed(false);
    const solar::test::AllocationScope scope;
    double checksum = 0;
    for (int n = 1; n <= 1000; ++n) {
        draw(n);
        const TrackResult r = g_tracker.track(view);
        checksum += double(r.box.x + r.distance);
    }
    const std::size_t allocations = scope.count();
    Eigen::internal::set_is_malloc_allowed(true);
    EXPECT_EQ(allocations, 0u);
    EXPECT_TRUE(std::isfinite(checksum));
    EXPECT_EQ(g_tracker.updates(), 1000u);
    std::printf("tracker: %zu bytes (sizeof)\n", sizeof(g_tracker));
}

}  // namespace
}  // namespace solar::track::test
