// The kernel watchdog (/dev/watchdog: WDIOC_SETTIMEOUT, WDIOC_KEEPALIVE, magic close) and
// systemd's notify protocol (READY=1, WATCHDOG=1 at half of WATCHDOG_USEC), kicked together.
#pragma once

#include <array>
#include <string_view>

#include "solar/hal/interfaces.hpp"

namespace solar::posix {

// systemd's sd_notify, written here (a datagram to $NOTIFY_SOCKET) so no libsystemd is needed.
// Without NOTIFY_SOCKET (not run by systemd) every call does nothing.
class SdNotify {
public:
    SdNotify() noexcept;  // reads NOTIFY_SOCKET and WATCHDOG_USEC
    ~SdNotify();
    SdNotify(const SdNotify&) = delete;
    SdNotify& operator=(const SdNotify&) = delete;
    bool send(std::string_view state) noexcept;  // e.g. "READY=1"
    [[nodiscard]] bool active() const noexcept { return fd_ >= 0; }
    // systemd's WatchdogSec (0: none); pings are due at half of it.
    [[nodiscard]] hal::StampNs watchdog_ns() const noexcept { return watchdog_ns_; }
    // WATCHDOG=1 if half the interval has passed since the last one.
    void ping(hal::StampNs now_ns) noexcept;

private:
    int fd_ = -1;
    std::array<char, 108> path_{};
    std::size_t path_len_ = 0;
    hal::StampNs watchdog_ns_ = 0, last_ping_ns_ = 0;
};

class WatchdogLinux {
public:
    // `device` empty: no hardware watchdog (systemd's alone, if any).
    WatchdogLinux(std::string_view device, hal::StampNs timeout_ns) noexcept;
    // Magic close: 'V' before closing, so a clean exit does not reboot the car.
    ~WatchdogLinux();
    WatchdogLinux(const WatchdogLinux&) = delete;
    WatchdogLinux& operator=(const WatchdogLinux&) = delete;

    hal::Status open() noexcept;  // opening starts the countdown
    void close() noexcept;        // magic close: the countdown stops
    void kick() noexcept;         // the device and systemd's watchdog
    [[nodiscard]] hal::StampNs timeout_ns() const noexcept { return timeout_ns_; }
    [[nodiscard]] bool device_open() const noexcept { return fd_ >= 0; }
    [[nodiscard]] std::uint64_t kicks() const noexcept { return kicks_; }  // the device took
    [[nodiscard]] std::uint64_t failed_kicks() const noexcept { return failed_kicks_; }
    [[nodiscard]] SdNotify& systemd() noexcept { return sd_; }

private:
    std::array<char, 128> path_{};
    int fd_ = -1;
    hal::StampNs timeout_ns_;
    std::uint64_t kicks_ = 0, failed_kicks_ = 0;
    SdNotify sd_;
};
static_assert(hal::Watchdog<WatchdogLinux>);

}  // namespace solar::posix
