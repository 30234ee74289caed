// The self-test's checks against the car's real devices (see checks.hpp for the table).
#include "checks.hpp"

#include <time.h>

#include <algorithm>
#include <cmath>

#include "golden_fixed_vectors.hpp"
#include "golden_vectors.hpp"
#include "loop_probe.hpp"
#include "solar/learn/crc32.hpp"
#include "solar/posix/sysfs.hpp"

// A detail longer than its line is cut short on purpose.
#pragma GCC diagnostic ignored "-Wformat-truncation"

namespace solar::selftest {
namespace {
using config_scalar = drive::config::Scalar;  // the car's learner scalar
hal::StampNs now_ns() noexcept {
    return posix::monotonic_ns();
}
const char* status(hal::Status s) noexcept {
    return hal::to_string(s).data();
}
}  // namespace

// Frames at the configured rate, with content (not one constant value) and fresh, increasing
// driver timestamps.
Outcome check_camera(Context& c) noexcept {
    if (c.camera_open != hal::Status::kOk)
        return outcome(Verdict::kFail, "cannot stream: %s", c.dev.camera.error().data());
    auto& cam = c.dev.camera;
    constexpr int kFrames = 30;
    const hal::StampNs start = now_ns();
    hal::StampNs first = 0, last = 0;
    int frames = 0, constant = 0, backwards = 0;
    while (frames < kFrames && now_ns() - start < 4 * hal::kNsPerS) {
        const auto f = cam.wait_latest(now_ns() + 200 * hal::kNsPerMs);
        if (!f) continue;
        if (frames == 0) first = f->stamp_ns;
        if (frames > 0 && f->stamp_ns <= last) ++backwards;
        last = f->stamp_ns;
        std::uint8_t lo = 255, hi = 0;
        for (int y = 0; y < f->height; y += 7)
            for (int x = 0; x < f->width * hal::bytes_per_pixel(f->format); x += 5) {
                lo = std::min(lo, f->row(y)[x]);
                hi = std::max(hi, f->row(y)[x]);
            }
        if (hi - lo < 8) ++constant;
        ++frames;
    }
    const double fps = frames > 1 ? (frames - 1) * 1e9 / static_cast<double>(last - first) : 0;
    const double age_ms = static_cast<double>(now_ns() - last) * 1e-6;
    // Fresh: the newest stamp within 250 ms of now, either way (some drivers stamp the frame's
    // end ahead of time; the drive loop never takes a stamp as newer than now).
    const bool ok = frames == kFrames && fps >= 0.8 * c.cfg.camera_fps && constant == 0 &&
                    backwards == 0 && age_ms < 250 && age_ms > -250;
    return outcome(ok ? Verdict::kPass : Verdict::kFail,
                   "%d of %d frames %dx%d at %.1f fps (configured %d), %d constant, %d "
                   "stamps not increasing, the newest stamp %+.0f ms before now",
                   frames, kFrames, cam.width(), cam.height(), fps, c.cfg.camera_fps, constant,
                   backwards, age_ms);
}

// Writes reach the device and are clamped to the calibration; neutral afterwards.
Outcome check_servo(Context& c) noexcept {
    auto& s = c.dev.servo;
    if (c.servo_open != hal::Status::kOk)
        return outcome(Verdict::kFail, "cannot open: %s", s.error().data());
    const hal::PulseCalibration& cal = s.calibration(hal::Channel::kSteering);
    // The self-test (on the bench) swings the steering to its limit; before arming, the car
    // only proves the neutral pulse reaches the device (outputs neutral until armed).
    const hal::PulseUs ask = c.pre_arm ? cal.centre : hal::PulseUs{cal.max.us + 400};
    const hal::PulseUs want = c.pre_arm ? cal.centre : cal.max;
    const hal::Status a = s.write(hal::Channel::kSteering, ask);
    const hal::PulseUs clamped = s.last_written(hal::Channel::kSteering);
    long long duty_ns = -1;
    if (s.kind() == linux_car::ServoKind::kSysfsPwm) {
        std::array<char, 300> p{};
        std::snprintf(p.data(), p.size(), "%s/pwmchip%d/pwm%d/duty_cycle",
                      c.cfg.sysfs_pwm_root.c_str(), c.cfg.servo[0].pwm.chip,
                      c.cfg.servo[0].pwm.channel);
        duty_ns = posix::read_integer(p.data()).value_or(-2);
    }
    const hal::Status b = s.write(hal::Channel::kSteering, cal.centre);
    const hal::Status t =
        s.write(hal::Channel::kThrottle, s.calibration(hal::Channel::kThrottle).centre);
    const bool reached = s.kind() != linux_car::ServoKind::kSysfsPwm || duty_ns == 1000LL * want.us;
    const bool ok = a == hal::Status::kOk && b == hal::Status::kOk && t == hal::Status::kOk &&
                    clamped == want && reached;
    return outcome(ok ? Verdict::kPass : Verdict::kFail,
                   "%s: %d us asked, %d us written (max %d), device duty %lld ns; neutral again",
                   s.kind() == linux_car::ServoKind::kSysfsPwm ? "sysfs PWM" : "PCA9685", ask.us,
                   clamped.us, cal.max.us, duty_ns);
}

// Echo through the bus from a second socket (two frames, ids 0x7A1 and 0x7A2, which are not the
// drive protocol's), the receive filter, and the error state; before arming only the state.
Outcome check_can(Context& c) noexcept {
    if (c.cfg.can_interface.empty()) return outcome(Verdict::kSkip, "no CAN interface configured");
    if (c.can_open != hal::Status::kOk)
        return outcome(Verdict::kFail, "%s: cannot open (%s)", c.cfg.can_interface.c_str(),
                       status(c.can_open));
    auto& bus = c.dev.can;
    if (c.pre_arm) {  // before arming, nothing but the drive's own ids goes on the bus
        const hal::CanCounters n = bus.counters();
        const bool ok = bus.state() != hal::BusState::kBusOff;
        return outcome(ok ? Verdict::kPass : Verdict::kFail,
                       "%s: open, state %d (3 = bus-off), rx %u bus errors %u overruns %u",
                       c.cfg.can_interface.c_str(), static_cast<int>(bus.state()), n.rx_frames,
                       n.bus_errors, n.rx_overrun);
    }
    linux_car::CanSocket probe(c.cfg.can_interface.view());
    if (probe.open() != hal::Status::kOk)
        return outcome(Verdict::kFail, "a second socket on %s cannot open",
                       c.cfg.can_interface.c_str());
    hal::CanFrame f, got;
    while (bus.receive(got, 0) == hal::Status::kOk) {
    }
    f.id = 0x7A1;  // not an id of the drive protocol
    f.dlc = 2;
    f.data[0] = 0x5E, f.data[1] = 0x1F;
    const bool sent = probe.send(f) == hal::Status::kOk;
    const bool echo = bus.receive(got, 200 * hal::kNsPerMs) == hal::Status::kOk && got.id == f.id &&
                      got.dlc == 2 && got.data[0] == 0x5E;
    // Only 0x7A2 may pass the filter: 0x7A1 sent first must not arrive.
    const std::array<hal::CanFilter, 1> only{hal::CanFilter{0x7A2, 0x7FF}};
    const bool filtered_ok = bus.set_filters(only) == hal::Status::kOk;
    f.id = 0x7A1;
    (void)probe.send(f);
    f.id = 0x7A2;
    (void)probe.send(f);
    const bool filtered =
        bus.receive(got, 200 * hal::kNsPerMs) == hal::Status::kOk && got.id == 0x7A2;
    (void)bus.set_filters({});
    const hal::CanCounters n = bus.counters();
    const bool ok =
        sent && echo && filtered_ok && filtered && bus.state() != hal::BusState::kBusOff;
    return outcome(ok ? Verdict::kPass : Verdict::kFail,
                   "%s: echo %s, filter %s, state %d, rx %u tx %u bus errors %u overruns %u",
                   c.cfg.can_interface.c_str(), echo ? "ok" : "missing", filtered ? "ok" : "leaks",
                   static_cast<int>(bus.state()), n.rx_frames, n.tx_frames, n.bus_errors,
                   n.rx_overrun);
}

// A signal, sticks centred and the mode switch low (disarmed), as the car must boot.
Outcome check_rc(Context& c) noexcept {
    if (c.cfg.rc_kind == linux_car::RcKind::kCanBridge)
        return outcome(Verdict::kSkip, "RC over CAN: the drive's RC timeout watches the bridge");
    if (c.rc_open != hal::Status::kOk)
        return outcome(Verdict::kFail, "gamepad %s cannot open (%s)", c.cfg.gamepad_device.c_str(),
                       status(c.rc_open));
    const hal::RcSample s = c.dev.rc.latest();
    const auto& d = c.dev.rc.gamepad().decoder();
    const bool centred = std::abs(d.steer()) < 0.1 && std::abs(d.throttle()) < 0.1;
    const bool low = d.mode_position() == 0;
    const bool ok = s.valid && centred && low;
    return outcome(ok ? Verdict::kPass : Verdict::kFail,
                   "gamepad %s: signal %s, steer %+.2f throttle %+.2f, mode switch %s",
                   c.cfg.gamepad_device.c_str(), s.valid ? "yes" : "no", d.steer(), d.throttle(),
                   low ? "low" : "not low");
}

// A write, a read back with its CRC, an atomic replacement, through the real writer thread.
Outcome check_storage(Context& c) noexcept {
    auto& st = c.dev.storage;
    static std::array<std::byte, 64 * 1024> a{}, b{}, back{};
    for (std::size_t i = 0; i < a.size(); ++i) {
        a[i] = static_cast<std::byte>(i * 7 + 1);
        b[i] = static_cast<std::byte>(i * 13 + 5);
    }
    const auto wait = [&](std::span<const std::byte> blob) {
        if (st.begin_write("selftest.probe", blob) != hal::Status::kOk)
            return hal::Status::kIoError;
        hal::Status r;
        while ((r = st.poll_write()) == hal::Status::kNotReady) {
            const timespec ms{0, 1'000'000};
            ::nanosleep(&ms, nullptr);
        }
        return r;
    };
    std::size_t n = 0;
    const bool w1 = wait(a) == hal::Status::kOk;
    const bool r1 = st.read("selftest.probe", back, n) == hal::Status::kOk && n == a.size() &&
                    learn::crc32(back) == learn::crc32(a);
    const bool w2 = wait(b) == hal::Status::kOk;
    const bool r2 = st.read("selftest.probe", back, n) == hal::Status::kOk && n == b.size() &&
                    learn::crc32(back) == learn::crc32(b);
    std::array<std::byte, 1> probe{};
    const bool no_temp = st.read("selftest.probe.tmp", probe, n) == hal::Status::kNotFound;
    (void)st.remove("selftest.probe");
    const bool ok = w1 && r1 && w2 && r2 && no_temp;
    return outcome(ok ? Verdict::kPass : Verdict::kFail,
                   "%s: write %s, read+CRC %s, replace %s, read+CRC %s, no temporary left %s",
                   c.cfg.storage_folder.c_str(), w1 ? "ok" : "failed", r1 ? "ok" : "differs",
                   w2 ? "ok" : "failed", r2 ? "ok" : "differs", no_temp ? "yes" : "no");
}

// Opens the watchdog (its countdown starts), kicks it, and closes it with the magic character
// (the countdown stops): the checks that follow take longer than a watchdog waits.
Outcome check_watchdog(Context& c) noexcept {
    if (c.cfg.watchdog_device.empty())
        return outcome(Verdict::kSkip, "no hardware watchdog configured");
    auto& w = c.dev.watchdog;
    if (w.open() != hal::Status::kOk || !w.device_open())
        return outcome(Verdict::kFail, "%s cannot open", c.cfg.watchdog_device.c_str());
    const std::uint64_t before = w.kicks();
    w.kick();
    const bool kicked = w.kicks() == before + 1;
    w.close();
    return outcome(kicked ? Verdict::kPass : Verdict::kFail,
                   "%s opened, timeout %lld s, kicked, closed with the magic character",
                   c.cfg.watchdog_device.c_str(),
                   static_cast<long long>(w.timeout_ns() / hal::kNsPerS));
}

// This CPU's float learner against the double reference's vectors committed in the repository.
Outcome check_golden(Context&) noexcept {
    const double d = golden_distance(golden_run<config_scalar>(), kGoldenReference);
    return outcome(d <= 1 ? Verdict::kPass : Verdict::kFail,
                   "encode %d values, decode %d pairs, %d lessons, %d predictions: %.3g of the "
                   "tolerance (%.0e relative) at worst",
                   kGoldenValues, kGoldenProbes, kGoldenLessons, kGoldenProbes, d,
                   kGoldenTolerance);
}

// The fixed-point learner (q16_16) against its committed vectors: bit for bit on every CPU.
Outcome check_golden_fixed(Context&) noexcept {
    const int n = golden_mismatches(golden_run<num::q16_16>(), kGoldenFixedReference);
    return outcome(n == 0 ? Verdict::kPass : Verdict::kFail,
                   "encode %d values, decode %d pairs, %d lessons, %d predictions in q16_16: %d "
                   "numbers differ from the committed ones (0 is bit-exact)",
                   kGoldenValues, kGoldenProbes, kGoldenLessons, kGoldenProbes, n);
}

}  // namespace solar::selftest
