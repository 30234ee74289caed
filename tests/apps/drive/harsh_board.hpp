// A simulated car whose devices misbehave on request (slow or failing storage, a camera that
// blocks past its deadline, a clock that jumps back, a failing servo, a bad mode channel, a CAN
// bus that refuses the whitelist), for the safety-model tests.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <optional>
#include <string>

#include "drive_fixture.hpp"
#include "solar/hal/fakes/can_loopback.hpp"
#include "solar/hal/fakes/fake_watchdog.hpp"
#include "solar/host_sim/board.hpp"

namespace solar::drive::test {

namespace hs = solar::host_sim;

struct Faults {
    hal::StampNs storage_latency_ns = 0;  // each write takes this long (a slow SD card)
    bool read_io_error = false;           // reads of existing blobs fail
    bool rename_fails = false;
    int writes_before_crash = -1;  // after this many writes nothing reaches the card (-1: never)
    hal::StampNs camera_overshoot_ns = 0;  // wait_latest returns this long after its deadline
    hal::StampNs clock_offset_ns = 0;      // the board clock reads the simulated time plus this
    std::optional<hal::Channel> failing_channel;  // its servo writes fail
    std::size_t mode_channel = 2;
    std::optional<int> throttle_stick_us;  // the person's throttle stick, replacing the teacher's
    std::optional<int> mode_switch_us;     // ... and the mode switch
    bool whitelist_fails = false;
    bool filters_fail = false;
    // tests/apps/drive/test_faults.cpp's faults:
    hal::StampNs camera_delay_ns = 0;   // frames arrive this much later than they were taken
    bool camera_repeats = false;        // the camera hands out its last frame again, every time
    bool camera_half_size = false;      // frames come at half the width and height
    std::optional<int> steer_stick_us;  // the person's steering stick, replacing the teacher's
    bool rc_dropped = false;            // the receiver reports no signal
    bool can_bus_off = false;           // the bus is off: nothing is received, sends fail
    const posix::FileOps* file_ops = nullptr;  // the storage's system calls (null: the kernel's)
};

class HarshClock {
public:
    HarshClock(hs::Simulation& sim, Faults& f) noexcept : sim_(sim), f_(f) {}
    [[nodiscard]] hal::StampNs now_ns() noexcept { return sim_.now_ns() + f_.clock_offset_ns; }
    void sleep_until(hal::StampNs t_ns) noexcept { sim_.advance_to(t_ns - f_.clock_offset_ns); }

private:
    hs::Simulation& sim_;
    Faults& f_;
};

class HarshCamera {
public:
    HarshCamera(hs::Simulation& sim, Faults& f) noexcept : sim_(sim), f_(f), inner_(sim) {}
    [[nodiscard]] std::optional<hal::Frame> try_latest() noexcept { return inner_.try_latest(); }
    [[nodiscard]] std::optional<hal::Frame> wait_latest(hal::StampNs deadline_ns) noexcept {
        if (f_.camera_repeats && last_) {  // waits out the deadline (time moves in physics steps)
            sim_.advance_to(deadline_ns - f_.clock_offset_ns + hs::Simulation::kPhysicsStepNs - 1);
            return last_;
        }
        auto frame = inner_.wait_latest(deadline_ns - f_.clock_offset_ns);
        if (f_.camera_overshoot_ns > 0) sim_.advance_to(sim_.now_ns() + f_.camera_overshoot_ns);
        if (!frame) return frame;
        frame->stamp_ns -= f_.camera_delay_ns;
        if (f_.camera_half_size) {  // the top-left quarter: another size, same stride
            frame->width /= 2;
            frame->height /= 2;
        }
        last_ = frame;
        return frame;
    }

private:
    hs::Simulation& sim_;
    Faults& f_;
    hs::SimCamera inner_;
    std::optional<hal::Frame> last_;
};

// Records the largest gap between steering writes, in simulated time.
class HarshServo {
public:
    HarshServo(hs::Simulation& sim, Faults& f) noexcept : sim_(sim), f_(f), inner_(sim) {}
    hal::Status write(hal::Channel c, hal::PulseUs p) noexcept {
        if (c == hal::Channel::kSteering) {
            if (last_write_ns_ >= 0)
                max_gap_ns = std::max(max_gap_ns, sim_.now_ns() - last_write_ns_);
            last_write_ns_ = sim_.now_ns();
        }
        if (f_.failing_channel == c) return hal::Status::kIoError;
        return inner_.write(c, p);
    }
    [[nodiscard]] const hal::PulseCalibration& calibration(hal::Channel c) const noexcept {
        return inner_.calibration(c);
    }
    [[nodiscard]] int update_rate_hz() const noexcept { return inner_.update_rate_hz(); }
    hal::StampNs max_gap_ns = 0;

private:
    hs::Simulation& sim_;
    Faults& f_;
    hs::SimServo inner_;
    hal::StampNs last_write_ns_ = -1;
};

class HarshRc {
public:
    HarshRc(hs::Simulation& sim, Faults& f) noexcept : sim_(sim), f_(f) {}
    [[nodiscard]] hal::RcSample latest() noexcept {
        hal::RcSample s = sim_.rc();
        if (f_.rc_dropped) s.valid = false;
        if (f_.steer_stick_us) s.pulse[0] = hal::PulseUs{*f_.steer_stick_us};
        if (f_.throttle_stick_us) s.pulse[1] = hal::PulseUs{*f_.throttle_stick_us};
        if (f_.mode_switch_us && f_.mode_channel < s.pulse.size())
            s.pulse[f_.mode_channel] = hal::PulseUs{*f_.mode_switch_us};
        return s;
    }
    [[nodiscard]] std::size_t mode_channel() const noexcept { return f_.mode_channel; }

private:
    hs::Simulation& sim_;
    Faults& f_;
};

class HarshCan : public hal::CanLoopback<512> {
public:
    explicit HarshCan(Faults& f) noexcept : f_(f) {}
    hal::Status set_tx_whitelist(std::span<const std::uint32_t> ids) noexcept {
        if (f_.whitelist_fails) return hal::Status::kInvalidArgument;
        return hal::CanLoopback<512>::set_tx_whitelist(ids);
    }
    hal::Status set_filters(std::span<const hal::CanFilter> filters) noexcept {
        if (f_.filters_fail) return hal::Status::kIoError;
        return hal::CanLoopback<512>::set_filters(filters);
    }
    // Bus-off: what other nodes sent is lost, and nothing goes out.
    hal::Status receive(hal::CanFrame& out, hal::StampNs timeout_ns) noexcept {
        sync_state();
        hal::Status st = hal::CanLoopback<512>::receive(out, timeout_ns);
        while (f_.can_bus_off && st == hal::Status::kOk)
            st = hal::CanLoopback<512>::receive(out, timeout_ns);
        return st;
    }
    hal::Status send(const hal::CanFrame& f) noexcept {
        sync_state();
        return hal::CanLoopback<512>::send(f);
    }

private:
    void sync_state() noexcept {
        if (f_.can_bus_off && state() != hal::BusState::kBusOff) set_state(hal::BusState::kBusOff);
        if (!f_.can_bus_off && state() == hal::BusState::kBusOff) set_state(hal::BusState::kActive);
    }
    Faults& f_;
};

// The host_sim file storage, slowed down or broken as `Faults` says. A blocking write takes
// its latency out of the simulated time; a started one completes that much later.
class HarshStorage {
public:
    HarshStorage(const std::string& dir, hs::Simulation& sim, Faults& f) noexcept
        : sim_(sim), f_(f), inner_(dir, posix::StorageFile::Completion::kInline) {
        if (f.file_ops) inner_.use_file_ops(*f.file_ops);
    }
    hal::Status write(std::string_view name, std::span<const std::byte> blob) noexcept {
        if (f_.storage_latency_ns > 0) sim_.advance_to(sim_.now_ns() + f_.storage_latency_ns);
        return store(name, blob);
    }
    hal::Status begin_write(std::string_view name, std::span<const std::byte> blob) noexcept {
        if (pending_) return hal::Status::kNotReady;
        pending_ = true;
        name_ = std::string(name);
        blob_ = blob;
        done_at_ns_ = sim_.now_ns() + f_.storage_latency_ns;
        return hal::Status::kOk;
    }
    hal::Status poll_write() noexcept {
        if (!pending_) return result_;
        if (sim_.now_ns() < done_at_ns_) return hal::Status::kNotReady;
        pending_ = false;
        return result_ = store(name_, blob_);
    }
    hal::Status read(std::string_view name, std::span<std::byte> out, std::size_t& size) noexcept {
        if (!neutral_at_first_read) {
            bool neutral = true;
            for (const hal::Channel c : {hal::Channel::kSteering, hal::Channel::kThrottle})
                neutral = neutral &&
                          sim_.servo_pulse(c) == sim_.servo_calibration(c).from_normalised(0.0);
            neutral_at_first_read = neutral;
        }
        const hal::Status st = inner_.read(name, out, size);
        if (f_.read_io_error && st != hal::Status::kNotFound) return hal::Status::kIoError;
        return st;
    }
    hal::Status remove(std::string_view name) noexcept { return inner_.remove(name); }
    hal::Status rename(std::string_view from, std::string_view to) noexcept {
        if (f_.rename_fails) return hal::Status::kIoError;
        return inner_.rename(from, to);
    }
    int writes = 0;
    std::optional<bool> neutral_at_first_read;  // were both servos neutral when boot first read?

private:
    hal::Status store(std::string_view name, std::span<const std::byte> blob) noexcept {
        ++writes;
        if (f_.writes_before_crash >= 0 && writes > f_.writes_before_crash)
            return hal::Status::kIoError;  // the power is gone: nothing reaches the card
        return inner_.write(name, blob);
    }
    hs::Simulation& sim_;
    Faults& f_;
    posix::StorageFile inner_;
    bool pending_ = false;
    std::string name_;
    std::span<const std::byte> blob_;
    hal::StampNs done_at_ns_ = 0;
    hal::Status result_ = hal::Status::kOk;
};

struct HarshBoard {
    using Camera = HarshCamera;
    using Servo = HarshServo;
    using Rc = HarshRc;
    using Can = HarshCan;
    using Clock = HarshClock;
    using Storage = HarshStorage;
    using Watchdog = hal::FakeWatchdog<HarshClock>;

    struct Devices {
        Devices(hs::Scenario sc, const std::string& dir, Faults& f)
            : sim(std::move(sc), true),
              clock(sim, f),
              camera(sim, f),
              servo(sim, f),
              rc(sim, f),
              can(f),
              storage(dir, sim, f),
              watchdog(clock, 200 * hal::kNsPerMs) {}
        hs::Simulation sim;
        Clock clock;
        Camera camera;
        Servo servo;
        Rc rc;
        Can can;
        Storage storage;
        Watchdog watchdog;
    };
};
static_assert(hal::Board<HarshBoard>);

// A car on HarshBoard; `faults` may be changed while it drives.
struct HarshCar {
    explicit HarshCar(const std::string& scenario, Faults f = {}, double hand_over_s = 1e9,
                      const std::string& storage = temp_dir("harsh"), double fps = 30,
                      const std::function<void(Settings&)>& tweak = {},
                      const std::function<void(HarshBoard::Devices&)>& before_boot = {},
                      Follower* follower = nullptr)
        : faults(f) {
        std::string error;
        auto sc =
            solar::host_sim::load_scenario(solar::host_sim::resolve_scenario(scenario), error);
        EXPECT_TRUE(sc) << error;
        sc->teacher.hand_over_s = hand_over_s;
        sc->duration_s = 400;
        sc->camera.fps = fps;
        dev = std::make_unique<HarshBoard::Devices>(std::move(*sc), storage, faults);
        settings = dh::settings_for(dev->sim);
        if (tweak) tweak(settings);
        brain().reset();
        loop = std::make_unique<DriveLoop<HarshBoard>>(*dev, brain(), settings);
        if (follower) loop->use_follower(*follower);
        if (before_boot) before_boot(*dev);
        boot = loop->boot();
    }
    StepRecord step() { return last = loop->step(); }
    StepRecord run_until(double t_s) {
        while (dev->sim.now_s() < t_s) step();
        return last;
    }
    [[nodiscard]] bool servos_neutral() const {
        for (const hal::Channel c : {hal::Channel::kSteering, hal::Channel::kThrottle})
            if (dev->sim.servo_pulse(c) != dev->sim.servo_calibration(c).from_normalised(0.0))
                return false;
        return true;
    }
    Faults faults;
    Settings settings;
    std::unique_ptr<HarshBoard::Devices> dev;
    std::unique_ptr<DriveLoop<HarshBoard>> loop;
    BootReport boot;
    StepRecord last;
};

}  // namespace solar::drive::test
