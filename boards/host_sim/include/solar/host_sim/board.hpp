// The host_sim board: the HAL made real by the simulator (camera renders, servo steers the
// simulated car, RC input is the teacher, time is the lockstep simulated clock).
#pragma once

#include <optional>
#include <string_view>

#include "solar/hal/fakes/can_loopback.hpp"
#include "solar/hal/fakes/fake_watchdog.hpp"
#include "solar/hal/interfaces.hpp"
#include "solar/host_sim/simulation.hpp"
#include "solar/posix/storage_file.hpp"

namespace solar::host_sim {

// Simulated time: sleeping is what moves the world forward.
class SimClock {
public:
    explicit SimClock(Simulation& sim) noexcept : sim_(sim) {}
    [[nodiscard]] hal::StampNs now_ns() noexcept { return sim_.now_ns(); }
    void sleep_until(hal::StampNs t_ns) noexcept { sim_.advance_to(t_ns); }

private:
    Simulation& sim_;
};

class SimCamera {
public:
    explicit SimCamera(Simulation& sim) noexcept : sim_(sim) {}

    [[nodiscard]] std::optional<hal::Frame> try_latest() noexcept {
        if (sim_.frame_sequence() == last_seq_) return std::nullopt;
        last_seq_ = sim_.frame_sequence();
        const auto& cam = sim_.scenario().camera;
        const hal::PixelFormat fmt = cam.rgb ? hal::PixelFormat::kRgb8 : hal::PixelFormat::kLuma8;
        return hal::Frame{sim_.frame().data(),
                          cam.width,
                          cam.height,
                          cam.width * hal::bytes_per_pixel(fmt),
                          fmt,
                          sim_.frame_stamp_ns(),
                          last_seq_};
    }
    // Runs the world until a new frame exists or the deadline has passed (time moves in
    // physics steps, so it returns up to one step after the deadline, never before it).
    [[nodiscard]] std::optional<hal::Frame> wait_latest(hal::StampNs deadline_ns) noexcept {
        while (true) {
            if (auto f = try_latest()) return f;
            if (sim_.now_ns() >= deadline_ns) return std::nullopt;
            const hal::StampNs next =
                sim_.next_frame_ns() + sim_.frame_period_ns() + Simulation::kPhysicsStepNs;
            const hal::StampNs last = deadline_ns + Simulation::kPhysicsStepNs - 1;
            sim_.advance_to(next < last ? next : last);
        }
    }

private:
    Simulation& sim_;
    std::uint64_t last_seq_ = 0;
};

class SimServo {
public:
    explicit SimServo(Simulation& sim) noexcept : sim_(sim) {}
    hal::Status write(hal::Channel c, hal::PulseUs p) noexcept {
        if (hal::index(c) >= hal::kServoChannels) return hal::Status::kInvalidArgument;
        sim_.charge_step_cost();
        sim_.set_servo(c, sim_.servo_calibration(c).clamp(p));
        return hal::Status::kOk;
    }
    [[nodiscard]] const hal::PulseCalibration& calibration(hal::Channel c) const noexcept {
        return sim_.servo_calibration(c);
    }
    [[nodiscard]] int update_rate_hz() const noexcept { return 50; }

private:
    Simulation& sim_;
};

// The teacher's transmitter: channel 0 steering, 1 throttle, 2 mode switch.
class SimRc {
public:
    explicit SimRc(Simulation& sim) noexcept : sim_(sim) {}
    [[nodiscard]] hal::RcSample latest() noexcept { return sim_.rc(); }
    [[nodiscard]] std::size_t mode_channel() const noexcept { return 2; }

private:
    Simulation& sim_;
};

struct HostSimBoard {
    using Camera = SimCamera;
    using Servo = SimServo;
    using Rc = SimRc;
    using Can = hal::CanLoopback<512>;  // about a socket's receive buffer of frames
    using Clock = SimClock;
    using Storage = posix::StorageFile;
    using Watchdog = hal::FakeWatchdog<SimClock>;

    // One simulated car with all its devices, created at start-up.
    struct Devices {
        Devices(Scenario sc, std::string_view storage_folder, bool render = true)
            : sim(std::move(sc), render),
              clock(sim),
              camera(sim),
              servo(sim),
              rc(sim),
              storage(storage_folder, posix::StorageFile::Completion::kInline),
              watchdog(clock, 200 * hal::kNsPerMs) {}
        Simulation sim;
        Clock clock;
        Camera camera;
        Servo servo;
        Rc rc;
        Can can;
        Storage storage;
        Watchdog watchdog;
    };
};
static_assert(hal::Board<HostSimBoard>);

// Manual driving for one camera period: the teacher's sticks straight to the servos (what
// the firmware's teach mode does, without learning). For tools, tests and benchmarks.
inline void step_manual(HostSimBoard::Devices& d) noexcept {
    const hal::RcSample rc = d.rc.latest();
    d.servo.write(hal::Channel::kSteering, rc.pulse[0]);
    d.servo.write(hal::Channel::kThrottle, rc.pulse[1]);
    d.clock.sleep_until(d.clock.now_ns() + d.sim.frame_period_ns());
}

}  // namespace solar::host_sim
