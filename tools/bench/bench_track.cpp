// solar-bench-core's tracker figures: one frame of the distribution-field tracker (DfTracker<>:
// 32 x 32 patch, 15 channels, radius 12) on YUYV frames of 160 x 120 and 320 x 240, the
// self-test's circling square (apps/selftest/track_probe.hpp), without and with the scale step
// person following uses; drawing the frames excluded.
#include <benchmark/benchmark.h>

#include <memory>
#include <solar/track/df_tracker.hpp>
#include <vector>

#include "track_probe.hpp"

namespace {

template <int W, int H, bool Scale = false>
void BM_TrackFrame(benchmark::State& state) {
    auto tracker = std::make_unique<solar::track::DfTracker<>>();
    if (Scale) {  // the drive app's person following: the size tried ±4 % a frame too
        solar::track::TrackParams p;
        p.scale_step = 0.04f;
        (void)tracker->set_params(p);
    }
    constexpr int kFrames = 60;  // one circle, drawn once before timing
    std::vector<std::unique_ptr<solar::selftest::TrackScene<W, H>>> frames;
    for (int n = 0; n <= kFrames; ++n) {
        frames.push_back(std::make_unique<solar::selftest::TrackScene<W, H>>());
        (void)frames.back()->draw(n);
    }
    (void)tracker->init(frames[0]->view(), frames[0]->draw(0));
    int n = 1;
    int evaluations = 0;
    for (auto _ : state) {
        const auto r = tracker->track(frames[static_cast<std::size_t>(n)]->view());
        evaluations += r.evaluations;
        benchmark::DoNotOptimize(r.box.x);
        n = n % kFrames + 1;
    }
    state.counters["shifts_compared"] =
        benchmark::Counter(evaluations, benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_TrackFrame<160, 120>)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TrackFrame<320, 240>)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TrackFrame<160, 120, true>)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TrackFrame<320, 240, true>)->Unit(benchmark::kMicrosecond);

}  // namespace
