// Fuzz target: scenario files (JSON, boards/host_sim/src/scenario.cpp) as `solar sim` and the
// suite read them. Properties: a refused file says why; an accepted one builds a world the
// simulator can run: finite, positive duration and rates, a camera within its documented sizes,
// roads of finite length that answer where a point lies.
#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz_check.hpp"
#include "solar/host_sim/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    std::string error;
    const auto sc = solar::host_sim::parse_scenario(text, "/nonexistent-scenario-dir", error);
    if (!sc) {
        SOLAR_FUZZ_REQUIRE(!error.empty(), "a refused scenario says why");
        return 0;
    }
    SOLAR_FUZZ_REQUIRE(std::isfinite(sc->duration_s) && sc->duration_s > 0,
                       "a finite, positive duration");
    SOLAR_FUZZ_REQUIRE(sc->camera.width >= 16 && sc->camera.width <= 1920 &&
                           sc->camera.height >= 12 && sc->camera.height <= 1080 &&
                           sc->camera.fps > 0 && sc->camera.fps <= 240,
                       "a camera within its documented sizes and rates");
    SOLAR_FUZZ_REQUIRE(sc->open_area || !sc->roads.roads.empty(), "roads, or open ground");
    for (const auto& road : sc->roads.roads) {
        SOLAR_FUZZ_REQUIRE(std::isfinite(road.length_m()) && road.length_m() >= 0,
                           "roads of finite length");
        for (const auto& [label, to] : road.next)
            SOLAR_FUZZ_REQUIRE(to >= 0 && to < static_cast<int>(sc->roads.roads.size()),
                               "a road leads to a road there is");
    }
    if (!sc->roads.roads.empty()) {
        const auto p = sc->roads.nearest(0.5, -0.25);
        SOLAR_FUZZ_REQUIRE(p.road >= 0 && std::isfinite(p.distance_m),
                           "every point has a nearest road");
        (void)sc->roads.on_road(3.0, 2.0, 0.1);
    }
    return 0;
}
