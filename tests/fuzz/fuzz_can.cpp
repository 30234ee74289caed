// Fuzz target: CAN frames, alone and in sequences, into the drive loop of a car whose RC comes
// over CAN (linux_car's RcCanBridge) — the receiver's checks, the RC bridge, heartbeats and
// commands, on a board of fakes. Every step: outputs within the servos' calibration and finite,
// neutral while disarmed or in failsafe, and a well-formed disarm heard in a step leaves the car
// disarmed after it, whatever came with it.
#include <fuzzer/FuzzedDataProvider.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <span>
#include <string_view>

#include "drive/drive_loop.hpp"
#include "fuzz_check.hpp"
#include "solar/hal/fakes/can_loopback.hpp"
#include "solar/hal/fakes/fake_camera.hpp"
#include "solar/hal/fakes/fake_clock.hpp"
#include "solar/hal/fakes/fake_servo.hpp"
#include "solar/hal/fakes/fake_watchdog.hpp"
#include "solar/linux_car/rc_gamepad.hpp"

namespace {

using namespace solar;
using drive::Mode;

// No model file, and saves that succeed at once (what is saved is the model fuzzers' business).
struct NoFiles {
    hal::Status write(std::string_view, std::span<const std::byte>) noexcept {
        return hal::Status::kOk;
    }
    hal::Status begin_write(std::string_view, std::span<const std::byte>) noexcept {
        return hal::Status::kOk;
    }
    hal::Status poll_write() noexcept { return hal::Status::kOk; }
    hal::Status read(std::string_view, std::span<std::byte>, std::size_t&) noexcept {
        return hal::Status::kNotFound;
    }
    hal::Status remove(std::string_view) noexcept { return hal::Status::kNotFound; }
    hal::Status rename(std::string_view, std::string_view) noexcept {
        return hal::Status::kNotFound;
    }
};

// Frames too narrow for the road features (16 of their 32 columns) unless `road`: the learner
// then neither predicts nor learns, and a step costs microseconds instead of milliseconds (the
// learner's arithmetic is not what this target fuzzes). One input in 16 drives with road frames,
// so CAN feedback (a reinforcement) and self-assessment are reached too; which ones is
// `input_hash`'s choice (fuzz_check.hpp says why not a byte of the input).
struct FuzzCamera : hal::FakeCamera<80, 60> {
    bool road = false;
    [[nodiscard]] std::optional<hal::Frame> try_latest() noexcept {
        auto f = FakeCamera::try_latest();
        if (f && !road) f->width = 16;
        return f;
    }
    [[nodiscard]] std::optional<hal::Frame> wait_latest(hal::StampNs) noexcept {
        return try_latest();
    }
};

struct FuzzBoard {
    using Camera = FuzzCamera;
    using Servo = hal::FakeServo;
    using Rc = linux_car::RcCanBridge;
    using Can = hal::CanLoopback<1024>;  // a step reads up to DriveLoop::kMaxCanPerStep
    using Clock = hal::FakeClock;
    using Storage = NoFiles;
    using Watchdog = hal::FakeWatchdog<hal::FakeClock>;
    struct Devices {
        Camera camera;
        Servo servo;
        Rc rc{2};
        Can can;
        Clock clock{hal::kNsPerS};
        Storage storage;
        Watchdog watchdog{clock, 200 * hal::kNsPerMs};
    };
};

// The ids a sender of this protocol would use, most of the time; any id otherwise.
constexpr std::uint32_t kIds[] = {drive::can::kIdCommand,   drive::can::kIdHeartbeat,
                                  drive::can::kIdRcBridgeA, drive::can::kIdRcBridgeB,
                                  drive::can::kIdTelemetry, drive::can::kIdStatus};

bool is_disarm(const hal::CanFrame& f) {
    const drive::can::Message* m = f.extended ? nullptr : drive::can::find_message(f.id);
    if (!m || f.id != drive::can::kIdCommand || f.dlc != m->dlc) return false;
    const drive::can::Command c = drive::can::unpack_command(f);
    return c.arm == drive::can::ArmRequest::kDisarm || c.mode == drive::can::ModeRequest::kDisarmed;
}

bool within(const hal::PulseCalibration& cal, hal::PulseUs p) {
    return p.us >= cal.min.us && p.us <= cal.max.us;
}

}  // namespace

static_assert(drive::DriveLoop<FuzzBoard>::kMaxCanPerStep == 1024);

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    // 1.5 MB of learners: made once, and emptied again only after an input with road frames
    // (only those reach the learners), which keeps the target's speed up.
    static auto* brain = new drive::Brain();
    static bool brain_used = true;
    if (brain_used) brain->reset();
    FuzzedDataProvider in(data, size);
    auto dev = std::make_unique<FuzzBoard::Devices>();
    for (std::size_t i = 0; i < dev->camera.pixels().size(); ++i)
        dev->camera.pixels()[i] = static_cast<std::uint8_t>((i * 37) % 251);
    drive::Settings s;
    s.roi_top_row = 20;
    dev->camera.road = (fuzz::input_hash(data, size) >> 28) == 0;
    drive::DriveLoop<FuzzBoard> loop(*dev, *brain, s);
    SOLAR_FUZZ_REQUIRE(loop.boot().ok(), "a board of fakes boots");
    struct Used {
        const drive::DriveLoop<FuzzBoard>& loop;
        ~Used() { brain_used = loop.counters().frames > 0 && road; }
        bool road;
    } used{loop, dev->camera.road};

    std::uint8_t bridge_counter = 0, heartbeat_counter = 0, command_counter = 0;
    std::size_t queued = 0;
    int steps = 0;
    bool disarm_queued = false;
    for (int op = 0; op < 400 && in.remaining_bytes() > 0; ++op) {
        hal::CanFrame f;
        switch (in.ConsumeIntegralInRange<int>(0, 9)) {
            case 0:
            case 1:
            case 2: {  // any frame, mostly with the protocol's ids
                f.id = in.ConsumeBool() ? kIds[in.ConsumeIntegralInRange<std::size_t>(0, 5)]
                                        : in.ConsumeIntegral<std::uint32_t>() & 0x1FFFFFFFu;
                f.extended = in.ConsumeIntegralInRange<int>(0, 7) == 0;
                if (!f.extended) f.id &= 0x7FFu;
                f.dlc = in.ConsumeIntegralInRange<std::uint8_t>(0, 8);
                for (auto& b : f.data) b = in.ConsumeIntegral<std::uint8_t>();
                break;
            }
            case 3:
            case 4: {  // a whole RC bridge sample, in sequence (so the car can arm and teach)
                drive::can::RcBridge rc;
                rc.pulse[0].us = in.ConsumeIntegralInRange<int>(800, 2200);
                rc.pulse[1].us = in.ConsumeIntegralInRange<int>(800, 2200);
                rc.pulse[2].us = in.ConsumeIntegralInRange<int>(800, 2200);
                rc.valid = in.ConsumeIntegralInRange<int>(0, 15) != 0;
                rc.counter = bridge_counter++;
                const auto pair = drive::can::pack(rc);
                dev->can.inject(pair[0]);
                f = pair[1];
                ++queued;
                break;
            }
            case 5:  // a heartbeat in sequence
                f = drive::can::frame_for(drive::can::kIdHeartbeat);
                f.data[0] = heartbeat_counter++;
                break;
            case 6: {  // a command with its counter in sequence, fields from the input
                drive::can::Command c;
                c.arm = static_cast<drive::can::ArmRequest>(in.ConsumeIntegralInRange<int>(0, 3));
                c.mode = static_cast<drive::can::ModeRequest>(in.ConsumeIntegralInRange<int>(0, 5));
                c.route = static_cast<drive::can::RoutePrior>(in.ConsumeIntegralInRange<int>(0, 3));
                c.feedback =
                    static_cast<drive::can::Feedback>(in.ConsumeIntegralInRange<int>(0, 3));
                c.speed_limit_mps = in.ConsumeFloatingPointInRange<double>(-1.0, 10.0);
                c.counter = static_cast<std::uint8_t>(command_counter++ & 15);
                f = drive::can::pack(c);
                break;
            }
            default: {  // a camera period (with jitter), a frame most of the time, one step
                dev->clock.advance(in.ConsumeIntegralInRange<hal::StampNs>(1, 80) * hal::kNsPerMs);
                if (in.ConsumeBool()) dev->camera.publish(dev->clock.now_ns());
                if (++steps > 256) return 0;
                const drive::StepRecord r = loop.step();
                const auto& cs = dev->servo.calibration(hal::Channel::kSteering);
                const auto& ct = dev->servo.calibration(hal::Channel::kThrottle);
                SOLAR_FUZZ_REQUIRE(within(cs, dev->servo.last(hal::Channel::kSteering)),
                                   "the steering pulse stays within its calibration");
                SOLAR_FUZZ_REQUIRE(within(ct, dev->servo.last(hal::Channel::kThrottle)),
                                   "the throttle pulse stays within its calibration");
                SOLAR_FUZZ_REQUIRE(std::isfinite(r.out_steer) && std::isfinite(r.out_throttle) &&
                                       std::fabs(r.out_steer) <= 1 &&
                                       std::fabs(r.out_throttle) <= 1,
                                   "outputs are finite and normalised");
                if (r.mode == Mode::kDisarmed || r.mode == Mode::kFailsafe)
                    SOLAR_FUZZ_REQUIRE(
                        r.out_throttle == 0.f &&
                            dev->servo.last(hal::Channel::kThrottle).us == ct.centre.us,
                        "no throttle while disarmed or in failsafe, at the ESC");
                if (disarm_queued && queued <= drive::DriveLoop<FuzzBoard>::kMaxCanPerStep)
                    SOLAR_FUZZ_REQUIRE(r.mode == Mode::kDisarmed || r.mode == Mode::kFailsafe,
                                       "a disarm heard in a step disarms the car");
                queued = 0;
                disarm_queued = false;
                continue;
            }
        }
        disarm_queued = disarm_queued || is_disarm(f);
        dev->can.inject(f);
        ++queued;
    }
    return 0;
}
