// The drive loop itself, run 1,000 steps over the HAL's fakes (a synthetic road frame, the
// person teaching), to measure on this CPU what the car's control step allocates and costs.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>

#include "drive/drive_loop.hpp"
#include "solar/hal/fakes/can_loopback.hpp"
#include "solar/hal/fakes/fake_camera.hpp"
#include "solar/hal/fakes/fake_clock.hpp"
#include "solar/hal/fakes/fake_rc.hpp"
#include "solar/hal/fakes/fake_servo.hpp"
#include "solar/hal/fakes/fake_watchdog.hpp"
#include "solar/hal/fakes/memory_storage.hpp"

namespace solar::selftest {

struct FakesBoard {
    using Camera = hal::FakeCamera<320, 240, hal::PixelFormat::kYuyv>;
    using Servo = hal::FakeServo;
    using Rc = hal::FakeRc;
    using Can = hal::CanLoopback<64>;
    using Clock = hal::FakeClock;
    using Storage = hal::MemoryStorage<2, 16>;  // too small for a model: saves fail, counted
    using Watchdog = hal::FakeWatchdog<hal::FakeClock>;
    struct Devices {
        Camera camera;
        Servo servo;
        Rc rc;
        Can can;
        Clock clock{hal::kNsPerS};
        Storage storage;
        Watchdog watchdog{clock, 200 * hal::kNsPerMs};
    };
};

struct LoopProbe {
    std::uint64_t steps = 0, lessons = 0, predictions = 0;
    std::uint64_t allocations = 0;  // during the steps after the first 10 (start-up)
    double step_p99_ms = 0, step_max_ms = 0;
};

// `count_allocations` reads the process's allocation counter.
template <class CountFn>
LoopProbe probe_loop(drive::Brain& brain, FakesBoard::Devices& d, CountFn count_allocations) {
    drive::Settings s;
    s.roi_top_row = 100;
    drive::DriveLoop<FakesBoard> loop(d, brain, s);
    (void)loop.boot();
    // A grey road on green grass in YUYV, bending as the steps go on.
    const auto paint = [&](int step) {
        auto& px = d.camera.pixels();
        const int centre = 160 + static_cast<int>(60.0 * std::sin(step * 0.01));
        for (int y = 0; y < 240; ++y)
            for (int x = 0; x < 320; x += 2) {
                const int half = 20 + y / 3;
                const bool road = x > centre - half && x < centre + half;
                std::uint8_t* p = &px[static_cast<std::size_t>(y * 640 + x * 2)];
                const auto Y = static_cast<std::uint8_t>(road ? 90 : 110 + (x * 7 + y * 3) % 17);
                p[0] = p[2] = Y;
                p[1] = road ? 128 : 100;
                p[3] = road ? 128 : 110;
            }
        return centre;
    };
    std::array<double, 1000> ms{};
    LoopProbe r;
    std::uint64_t before = 0;
    for (int i = 0; i < 1000; ++i) {
        const int centre = paint(i);
        d.clock.advance(33 * hal::kNsPerMs);
        d.camera.publish(d.clock.now_ns());
        const hal::StampNs now = d.clock.now_ns();
        const double steer = std::clamp((160 - centre) / 80.0, -1.0, 1.0);
        d.rc.set_pulse(0, hal::PulseUs{static_cast<std::int32_t>(1500 + 500 * steer)}, now);
        d.rc.set_pulse(1, hal::PulseUs{1700}, now);
        d.rc.set_pulse(2, hal::PulseUs{i < 3 ? 1000 : 1500}, now);  // low, then teach
        if (i == 10) before = count_allocations();
        const auto t0 = std::chrono::steady_clock::now();
        const drive::StepRecord rec = loop.step();
        ms[static_cast<std::size_t>(i)] =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        r.lessons += rec.lesson ? 1 : 0;
        r.predictions += rec.predicted ? 1 : 0;
    }
    r.allocations = count_allocations() - before;
    r.steps = 1000;
    std::sort(ms.begin(), ms.end());
    r.step_p99_ms = ms[989];
    r.step_max_ms = ms.back();
    return r;
}

}  // namespace solar::selftest
