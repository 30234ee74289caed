// RcGamepad and GamepadDecoder: evdev input_event frames (EV_ABS, EV_KEY, EV_SYN) to RC pulses,
// the device opened non-blocking with monotonic event times, reopened after it goes away.
#include "solar/linux_car/rc_gamepad.hpp"

#include "solar/posix/clock_monotonic.hpp"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>

namespace solar::linux_car {
namespace {
using posix::monotonic_ns;
bool valid_axis(int a) noexcept {
    return a >= 0 && a < ABS_CNT;
}
}  // namespace

void GamepadDecoder::set_range(int axis, AxisRange r) noexcept {
    if (!valid_axis(axis) || r.max <= r.min) return;
    range_[static_cast<std::size_t>(axis)] = r;
    // Until the device says otherwise, the axis rests at its centre.
    value_[static_cast<std::size_t>(axis)] = r.min + (r.max - r.min) / 2;
}

void GamepadDecoder::set_axis(int axis, int value) noexcept {
    if (!valid_axis(axis)) return;
    value_[static_cast<std::size_t>(axis)] = value;
    changed_[static_cast<std::size_t>(axis)] = false;
    if (axis == m_.mode_axis) mode_ = mode_position();
}

bool GamepadDecoder::feed(const input_event& e) noexcept {
    if (e.type == EV_SYN && e.code == SYN_DROPPED) {
        dropping_ = true;  // the kernel's buffer overran: this frame is incomplete
        changed_.fill(false);
        pending_mode_ = -1;
        return false;
    }
    if (e.type == EV_SYN && e.code == SYN_REPORT) {
        if (dropping_) {
            dropping_ = false;
            resync_ = true;  // the owner reads the device's state now
            return true;
        }
        for (std::size_t a = 0; a < changed_.size(); ++a)
            if (changed_[a]) value_[a] = pending_[a], changed_[a] = false;
        if (pending_mode_ >= 0) mode_ = pending_mode_, pending_mode_ = -1;
        if (m_.mode_axis >= 0) mode_ = mode_position();
        return true;
    }
    if (dropping_) return false;
    if (e.type == EV_ABS && valid_axis(e.code)) {
        pending_[e.code] = e.value;
        changed_[e.code] = true;
    } else if (e.type == EV_KEY && e.value == 1) {  // a press (not the release, not repeat)
        for (int i = 0; i < 3; ++i)
            if (m_.mode_buttons[static_cast<std::size_t>(i)] == e.code) pending_mode_ = i;
    }
    return false;
}

double GamepadDecoder::axis_value(int axis, bool invert) const noexcept {
    if (!valid_axis(axis)) return 0;
    const AxisRange r = range_[static_cast<std::size_t>(axis)];
    const double half = 0.5 * (static_cast<double>(r.max) - r.min);
    const double mid = 0.5 * (static_cast<double>(r.max) + r.min);
    double u = (value_[static_cast<std::size_t>(axis)] - mid) / half;
    u = u < -1 ? -1 : (u > 1 ? 1 : u);
    const double db = m_.dead_band;
    u = std::abs(u) <= db ? 0.0 : (u - std::copysign(db, u)) / (1.0 - db);
    return invert ? -u : u;
}

int GamepadDecoder::mode_position() const noexcept {
    if (m_.mode_axis < 0) return mode_;
    const double u = axis_value(m_.mode_axis, false);  // -1 .. 1 (with the dead band)
    return u < -1.0 / 3 ? 0 : (u > 1.0 / 3 ? 2 : 1);
}

std::array<hal::PulseUs, hal::kRcChannels> GamepadDecoder::pulses() const noexcept {
    std::array<hal::PulseUs, hal::kRcChannels> p{};
    const auto us = [](double u) {
        return hal::PulseUs{static_cast<std::int32_t>(std::lround(1500 + 500 * u))};
    };
    p[0] = us(steer());
    p[1] = us(throttle());
    if (m_.mode_channel < p.size())
        p[m_.mode_channel] =
            hal::PulseUs{mode_position() == 0 ? 1000 : (mode_position() == 1 ? 1500 : 2000)};
    return p;
}

RcGamepad::RcGamepad(std::string_view device, const GamepadMapping& m) noexcept : m_(m), dec_(m) {
    std::snprintf(path_.data(), path_.size(), "%.*s", static_cast<int>(device.size()),
                  device.data());
}

RcGamepad::~RcGamepad() {
    close_device();
}

void RcGamepad::close_device() noexcept {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
}

hal::Status RcGamepad::open() noexcept {
    close_device();
    last_open_try_ns_ = monotonic_ns();
    const int fd = ::open(path_.data(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) return hal::Status::kIoError;
    int clock = CLOCK_MONOTONIC;
    (void)::ioctl(fd, EVIOCSCLOCKID, &clock);
    for (const int axis : {m_.steer_axis, m_.throttle_axis, m_.mode_axis}) {
        if (axis < 0) continue;
        input_absinfo info{};
        if (::ioctl(fd, EVIOCGABS(static_cast<unsigned>(axis)), &info) < 0 ||
            info.maximum <= info.minimum) {
            ::close(fd);
            return hal::Status::kInvalidArgument;
        }
        dec_.set_range(axis, {info.minimum, info.maximum});
        dec_.set_axis(axis, info.value);
    }
    fd_ = fd;
    last_event_ns_ = monotonic_ns();
    return hal::Status::kOk;
}

void RcGamepad::resync() noexcept {
    for (const int axis : {m_.steer_axis, m_.throttle_axis, m_.mode_axis}) {
        input_absinfo info{};
        if (axis >= 0 && ::ioctl(fd_, EVIOCGABS(static_cast<unsigned>(axis)), &info) == 0)
            dec_.set_axis(axis, info.value);
    }
    dec_.resynced();
}

hal::RcSample RcGamepad::latest() noexcept {
    const hal::StampNs now = monotonic_ns();
    if (fd_ < 0 && now - last_open_try_ns_ >= hal::kNsPerS / 2) (void)open();
    hal::RcSample s;
    if (fd_ < 0) return s;  // no device: no signal
    std::array<input_event, 64> ev{};
    while (true) {
        const ssize_t n = ::read(fd_, ev.data(), sizeof(ev));
        if (n < 0 && errno == EINTR) continue;
        if (n < 0 && errno == EAGAIN) break;
        if (n <= 0) {  // ENODEV: unplugged, or out of range
            close_device();
            ++disconnects_;
            return s;
        }
        for (std::size_t i = 0; i < static_cast<std::size_t>(n) / sizeof(input_event); ++i)
            dec_.feed(ev[i]);
        if (dec_.needs_resync()) resync();
        last_event_ns_ = now;
    }
    if (m_.silence_timeout_ns > 0 && now - last_event_ns_ > m_.silence_timeout_ns) return s;
    s.pulse = dec_.pulses();
    s.valid = true;
    s.stamp_ns = now;
    return s;
}

}  // namespace solar::linux_car
