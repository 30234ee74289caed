// solar-bench-drive: time per drive-loop step at the drive configuration (apps/drive/
// config.hpp): features, prediction (steering + throttle + regression + self-assessment),
// a lesson and its parts, the bandwidth each learner's update and the steering prediction
// reach against STREAM's copy and triad (tools/bench/roofline.hpp), a frame on a stream of
// frames (features, prediction, lesson), and the whole step on host_sim (which includes rendering
// the frame).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "drive/drive_loop.hpp"
#include "roofline.hpp"
#include "solar/car_learner.hpp"
#include "solar/host_sim/board.hpp"
#include "solar/host_sim/scenario.hpp"

namespace {

namespace hs = solar::host_sim;
namespace drive = solar::drive;
namespace cfg = solar::drive::config;

drive::Brain g_brain;

std::unique_ptr<hs::HostSimBoard::Devices> world(double hand_over_s) {
    std::string error;
    auto sc = hs::load_scenario(hs::resolve_scenario("loop"), error);
    if (!sc) std::abort();
    sc->duration_s = 1e5;
    sc->teacher.hand_over_s = hand_over_s;
    return std::make_unique<hs::HostSimBoard::Devices>(std::move(*sc), "/tmp/solar-bench-drive");
}

drive::Settings settings(const hs::HostSimBoard::Devices& d) {
    drive::Settings s;
    s.safety.frame_period_ns = d.sim.frame_period_ns();
    s.roi_top_row = static_cast<int>(std::ceil(d.sim.renderer().horizon_row())) + 2;
    s.save_period_ns = 1'000'000 * solar::hal::kNsPerS;  // saving is not what is timed here
    return s;
}

// A taught learner and a current frame, for the part benchmarks.
struct Taught {
    std::unique_ptr<hs::HostSimBoard::Devices> d = world(1e9);
    solar::hal::Frame frame{};
    int top = 0;
    Taught() {
        g_brain.reset();
        drive::DriveLoop<hs::HostSimBoard> loop(*d, g_brain, settings(*d));
        (void)loop.boot();
        while (d->sim.now_s() < 30) (void)loop.step();
        frame = *loop.frame();
        top = settings(*d).roi_top_row;
    }
    // The frame as the drive loop hands it to the features (RGB on host_sim).
    [[nodiscard]] solar::features::ImageView view() const {
        return drive::DriveLoop<hs::HostSimBoard>::view(frame);
    }
};

void BM_Features(benchmark::State& state) {
    static Taught t;
    for (auto _ : state) {
        g_brain.features.compute(t.view(), t.top);
        benchmark::DoNotOptimize(g_brain.features.input.count);
    }
}
BENCHMARK(BM_Features);

void BM_PredictSteerThrottle(benchmark::State& state) {
    static Taught t;
    g_brain.features.compute(t.view(), t.top);
    const solar::channels::Encoder<solar::channels::Cos2Basis, cfg::SteerLayout> enc(
        cfg::SteerLayout(-1.f, 1.f));
    for (auto _ : state) {
        solar::channels::Dense<float, cfg::kSteerChannels> u;
        solar::channels::Dense<float, cfg::kThrottleChannels> ut;
        cfg::SteerLearner::Projection projection;
        g_brain.steer.predict(g_brain.features.input, u, g_brain.steer.params().divergence_power,
                              &projection);
        g_brain.throttle.predict(g_brain.features.input, ut);
        const auto sel = solar::learn::select_mode<cfg::kModes>(enc.layout(), u);
        const float y = g_brain.regression.refine(sel.mode(), u, g_brain.features.thumb, 0.f);
        const auto act = solar::learn::output_from<float, cfg::kSteerChannels>(enc.encode(y));
        benchmark::DoNotOptimize(g_brain.steer.match(projection, act));
    }
}
BENCHMARK(BM_PredictSteerThrottle);

void BM_Lesson(benchmark::State& state) {
    static Taught t;
    const solar::channels::Encoder<solar::channels::Cos2Basis, cfg::SteerLayout> enc(
        cfg::SteerLayout(-1.f, 1.f));
    const solar::channels::Encoder<solar::channels::Cos2Basis, cfg::ThrottleLayout> tenc(
        cfg::ThrottleLayout(0.f, 1.f));
    const auto u = solar::learn::output_from<float, cfg::kSteerChannels>(enc.encode(0.1f));
    const auto ut = solar::learn::output_from<float, cfg::kThrottleChannels>(tenc.encode(0.5f));
    for (auto _ : state) {
        g_brain.steer.update(g_brain.features.input, u);
        g_brain.throttle.update(g_brain.features.input, ut);
        g_brain.regression.train(g_brain.features.thumb, 0.1f, u);
    }
}
BENCHMARK(BM_Lesson);

// Bandwidth figures of a hot path, `call` timed one call per iteration: the bytes it touches per
// call; what it achieves at its best call (as STREAM reports the best of its passes) and on
// average; STREAM's copy and triad over the same working set (the learner's size), measured in
// the same run. bandwidth_ratio is the best call's against the triad, mean_bandwidth_ratio the
// average's.
template <class Call>
void roofline(benchmark::State& state, const solar::bench::Traffic& traffic,
              std::size_t working_set_bytes, Call call) {
    solar::bench::CallTimes times;
    for (auto _ : state) times.time(call);
    const double best = times.best_gbps(traffic.bytes());
    const double mean = times.mean_gbps(traffic.bytes());
    const double triad = solar::bench::stream_gbps(solar::bench::Stream::kTriad, working_set_bytes);
    state.counters["touched_bytes"] = traffic.bytes();
    state.counters["achieved_GBps"] = best;
    state.counters["mean_GBps"] = mean;
    state.counters["copy_GBps"] =
        solar::bench::stream_gbps(solar::bench::Stream::kCopy, working_set_bytes);
    state.counters["triad_GBps"] = triad;
    state.counters["bandwidth_ratio"] = best / triad;
    state.counters["mean_bandwidth_ratio"] = mean / triad;
}

// The lesson's parts: each learner's update (with its bandwidth) and the regression's training.
template <class Learner, class Layout>
void update_bench(benchmark::State& state, Learner& learner, Layout layout, float y) {
    static Taught t;
    const solar::channels::Encoder<solar::channels::Cos2Basis, Layout> enc(layout);
    const auto u = solar::learn::output_from<float, Learner::kOutputs>(enc.encode(y));
    const auto& v = g_brain.features.input;
    roofline(state, solar::bench::qhebb_update_traffic<Learner::kOutputs, float>(v, u),
             sizeof(Learner), [&] { learner.update(v, u); });
}
void BM_LessonSteer(benchmark::State& state) {
    update_bench(state, g_brain.steer, cfg::SteerLayout(-1.f, 1.f), 0.1f);
}
BENCHMARK(BM_LessonSteer);
void BM_LessonThrottle(benchmark::State& state) {
    update_bench(state, g_brain.throttle, cfg::ThrottleLayout(0.f, 1.f), 0.5f);
}
BENCHMARK(BM_LessonThrottle);

// The steering learner's prediction alone (KL weights against the current marginal).
void BM_PredictSteer(benchmark::State& state) {
    static Taught t;
    const auto& v = g_brain.features.input;
    solar::channels::Dense<float, cfg::kSteerChannels> u;
    roofline(state, solar::bench::qhebb_predict_traffic<cfg::kSteerChannels, float>(v),
             sizeof(cfg::SteerLearner), [&] {
                 g_brain.steer.predict(v, u);
                 benchmark::DoNotOptimize(u.data());
             });
}
BENCHMARK(BM_PredictSteer);
void BM_LessonRegression(benchmark::State& state) {
    static Taught t;
    const solar::channels::Encoder<solar::channels::Cos2Basis, cfg::SteerLayout> enc(
        cfg::SteerLayout(-1.f, 1.f));
    const auto u = solar::learn::output_from<float, cfg::kSteerChannels>(enc.encode(0.1f));
    for (auto _ : state) g_brain.regression.train(g_brain.features.thumb, 0.1f, u);
}
BENCHMARK(BM_LessonRegression);

// A frame as the car takes it, on a stream of kStreamFrames different frames of the loop (a
// repeated frame keeps the 4 MB learner's active columns in the cache; a stream reads them
// from memory, as the car and `solar bench peers` do): the features, the car's whole
// prediction (CarLearner::drive), and for teaching the lesson from the person's sticks on that
// frame: peers' qhebb_frame_us. Each benchmark teaches the brain 30 s afresh when it first runs
// (what the teaching benchmark learned does not carry into the driving one).
struct Stream {
    static constexpr int kStreamFrames = 64;
    solar::cli::CarLearner car{g_brain};  // first: it forgets what the brain knew
    std::vector<std::vector<std::uint8_t>> pixels;
    std::vector<std::pair<float, float>> sticks;  // the person's steering and throttle
    solar::hal::Frame format{};
    int top = 0;
    Stream() {
        auto d = world(1e9);
        drive::DriveLoop<hs::HostSimBoard> loop(*d, g_brain, settings(*d));
        (void)loop.boot();
        while (d->sim.now_s() < 30) (void)loop.step();
        for (int n = 0; n < kStreamFrames; ++n) {
            const drive::StepRecord r = loop.step();
            format = *loop.frame();
            pixels.emplace_back(
                format.data,
                format.data + static_cast<std::ptrdiff_t>(format.height) * format.stride_bytes);
            sticks.emplace_back(r.stick_steer, r.stick_throttle);
        }
        top = settings(*d).roi_top_row;
    }
    [[nodiscard]] solar::features::ImageView view(std::size_t n) const {
        solar::hal::Frame f = format;
        f.data = pixels[n % pixels.size()].data();
        return drive::DriveLoop<hs::HostSimBoard>::view(f);
    }
};
template <bool Teach>
void frame_bench(benchmark::State& state) {
    static Stream s;  // one per instantiation: teaching and driving each have theirs
    std::size_t n = 0;
    for (auto _ : state) {
        const std::size_t i = n++ % s.pixels.size();
        if (!s.car.see(s.view(i), s.top)) state.SkipWithError("no features");
        benchmark::DoNotOptimize(s.car.drive());
        if constexpr (Teach) s.car.learn(s.sticks[i].first, s.sticks[i].second);
    }
}
void BM_FrameTeaching(benchmark::State& s) {
    frame_bench<true>(s);
}
void BM_FrameDriving(benchmark::State& s) {
    frame_bench<false>(s);
}
BENCHMARK(BM_FrameTeaching);
BENCHMARK(BM_FrameDriving);

// The whole step on the simulated car: teaching (features + predict + lesson) or driving
// (features + predict), plus host_sim's physics and rendering of the next frame.
void step_bench(benchmark::State& state, double hand_over_s) {
    auto d = world(hand_over_s);
    g_brain.reset();
    drive::DriveLoop<hs::HostSimBoard> loop(*d, g_brain, settings(*d));
    (void)loop.boot();
    while (d->sim.now_s() < 61) (void)loop.step();
    for (auto _ : state) benchmark::DoNotOptimize(loop.step().out_steer);
    state.counters["bytes_learner"] = static_cast<double>(sizeof(drive::Brain));
}
void BM_LoopStepTeaching(benchmark::State& s) {
    step_bench(s, 1e9);
}
void BM_LoopStepAutonomous(benchmark::State& s) {
    step_bench(s, 60);
}
BENCHMARK(BM_LoopStepTeaching);
BENCHMARK(BM_LoopStepAutonomous);

}  // namespace

BENCHMARK_MAIN();
