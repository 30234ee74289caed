// solar-bench-sim: simulated steps per second of host_sim, with and without rendering 160x120
// (camera-like, and the first point-sampled renderer for comparison).
#include <benchmark/benchmark.h>

#include <solar/host_sim/board.hpp>

namespace {

namespace hs = solar::host_sim;
namespace hal = solar::hal;

// The obstacle scenario, rendered camera-like (kArea) unless `point` (the first renderer, which
// the shipped five still use).
hs::Scenario scenario(bool rgb, bool point = false) {
    std::string error;
    auto sc = hs::load_scenario(hs::resolve_scenario("obstacle"), error);
    if (!sc) std::abort();
    sc->camera.rgb = rgb;
    sc->camera.filter = point ? hs::CameraSpec::Filter::kPoint : hs::CameraSpec::Filter::kArea;
    sc->duration_s = 1e6;  // no path log growth limit matters here
    return *sc;
}

// One step = one camera period: the teacher's sticks to the servos, physics, frame, metrics.
void run(benchmark::State& state, bool render, bool rgb, bool point = false) {
    hs::HostSimBoard::Devices d(scenario(rgb, point), "/tmp", render);
    for (auto _ : state) {
        hs::step_manual(d);
        benchmark::DoNotOptimize(d.sim.frame().data());
    }
    state.SetItemsProcessed(state.iterations());
    state.counters["sim_s_per_s"] =
        benchmark::Counter(static_cast<double>(state.iterations()) / d.sim.scenario().camera.fps,
                           benchmark::Counter::kIsRate);
}

void BM_StepRenderLuma160x120(benchmark::State& s) {
    run(s, true, false);
}
void BM_StepRenderRgb160x120(benchmark::State& s) {
    run(s, true, true);
}
void BM_StepRenderRgb160x120PointSampled(benchmark::State& s) {
    run(s, true, true, true);
}
void BM_StepNoRender(benchmark::State& s) {
    run(s, false, false);
}

void BM_RenderOnlyLuma160x120(benchmark::State& state) {
    const hs::Simulation sim(scenario(false), false);
    std::vector<std::uint8_t> out(160 * 120);
    for (auto _ : state) {
        sim.render_view(out.data(), false);
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(state.iterations());
}

// The renderer alone on one thread (the steps above use two where there are two cores).
void BM_RenderOnlyRgb160x120OneThread(benchmark::State& state) {
    const hs::Scenario sc = scenario(true);
    const hs::Ground ground(sc);
    const hs::Renderer renderer(sc.camera, false);
    std::vector<std::uint8_t> out(160 * 120 * 3);
    const hs::Simulation sim(sc, false);
    const hs::Pose2 cam = sim.vehicle().camera_pose();
    for (auto _ : state) {
        renderer.render(ground, cam, {}, hs::LightState{}, 1, true, out.data());
        benchmark::DoNotOptimize(out.data());
    }
    state.SetItemsProcessed(state.iterations());
}

BENCHMARK(BM_StepRenderLuma160x120)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_StepRenderRgb160x120)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_StepRenderRgb160x120PointSampled)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_StepNoRender)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RenderOnlyLuma160x120)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RenderOnlyRgb160x120OneThread)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
