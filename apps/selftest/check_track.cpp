// The tracker check: the distribution-field tracker follows a circling square at 160 x 120 and
// 320 x 240 (YUYV, as the camera delivers), allocates nothing, and fits the camera's frame period.
#include "checks.hpp"
#include "track_probe.hpp"

namespace solar::selftest {

Outcome check_tracker(Context& c) noexcept {
    if (!c.allocation_count)
        return outcome(Verdict::kFail, "no allocation counter in this program");
    static track::DfTracker<> tracker;  // 1.2 MB: static storage, as on the car
    static TrackScene<160, 120> small;
    static TrackScene<320, 240> large;
    const std::size_t before = c.allocation_count();
    const TrackTiming s = time_tracker(tracker, small, 60);
    const TrackTiming l = time_tracker(tracker, large, 60);
    const std::size_t allocations = c.allocation_count() - before;
    const double budget_us = 1e6 / std::max(1, c.cfg.camera_fps);
    const bool ok = allocations == 0 && s.min_iou > 0.5f && l.min_iou > 0.5f &&
                    s.mean_us <= budget_us && l.mean_us <= budget_us;
    return outcome(ok ? Verdict::kPass : Verdict::kFail,
                   "160x120: %.0f us a frame (max %.0f), 320x240: %.0f us (max %.0f); frame "
                   "period %.0f us; overlap at least %.2f; %zu allocations",
                   s.mean_us, s.max_us, l.mean_us, l.max_us, budget_us,
                   static_cast<double>(std::min(s.min_iou, l.min_iou)), allocations);
}

}  // namespace solar::selftest
