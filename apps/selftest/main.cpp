// solar-selftest: the car computer's devices and the learner's loop checked on the target;
// prints PASS|FAIL|SKIP lines and "N passed, M failed, K skipped"; exit 0 only if no
// mandatory check failed.
#include <CLI/CLI.hpp>
#include <cstdio>

#include "alloc_counter.hpp"
#include "checks.hpp"

namespace {
solar::linux_car::CarConfig g_cfg = solar::linux_car::kDefaultCar;
}

int main(int argc, char** argv) {
    CLI::App app{"solar-selftest: checks the car computer's devices and the learner"};
    std::string config = "/etc/solar/car.toml";
    app.add_option("--config", config, "the car's configuration file")->capture_default_str();
    CLI11_PARSE(app, argc, argv);
    if (const std::string e = solar::linux_car::load_car_config(config, g_cfg); !e.empty()) {
        std::fprintf(stderr, "solar-selftest: %s\n", e.c_str());
        return 2;
    }
    static solar::linux_car::LinuxCarBoard::Devices dev(g_cfg);
    solar::selftest::Context ctx = solar::selftest::open_devices(dev, g_cfg);
    ctx.allocation_count = []() noexcept { return solar::test::allocation_count(); };
    const auto s = solar::selftest::run_checks(ctx, false, stdout);
    std::printf("%d passed, %d failed, %d skipped\n", s.passed, s.failed, s.skipped);
    return s.mandatory_failed == 0 ? 0 : 1;
}
