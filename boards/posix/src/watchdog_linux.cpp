// WatchdogLinux (Documentation/watchdog/watchdog-api.rst) and SdNotify (sd_notify(3)'s
// protocol: one datagram per message on the AF_UNIX socket in $NOTIFY_SOCKET).
#include "solar/posix/watchdog_linux.hpp"
#include "solar/posix/clock_monotonic.hpp"

#include <fcntl.h>
#include <linux/watchdog.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace solar::posix {
namespace {}  // namespace

SdNotify::SdNotify() noexcept {
    const char* sock = std::getenv("NOTIFY_SOCKET");
    if (!sock || (sock[0] != '/' && sock[0] != '@')) return;
    path_len_ = std::strlen(sock);
    if (path_len_ >= path_.size()) return;
    std::memcpy(path_.data(), sock, path_len_);
    if (path_[0] == '@') path_[0] = '\0';  // an abstract socket
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (const char* usec = std::getenv("WATCHDOG_USEC")) {
        const long long us = std::atoll(usec);
        if (us > 0) watchdog_ns_ = us * 1000;
    }
}

SdNotify::~SdNotify() {
    if (fd_ >= 0) ::close(fd_);
}

bool SdNotify::send(std::string_view state) noexcept {
    if (fd_ < 0) return false;
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, path_.data(), path_len_);
    const auto len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + path_len_);
    return ::sendto(fd_, state.data(), state.size(), MSG_NOSIGNAL,
                    reinterpret_cast<const sockaddr*>(&addr),
                    len) == static_cast<ssize_t>(state.size());
}

void SdNotify::ping(hal::StampNs now_ns) noexcept {
    if (fd_ < 0 || watchdog_ns_ <= 0 || now_ns - last_ping_ns_ < watchdog_ns_ / 2) return;
    if (send("WATCHDOG=1")) last_ping_ns_ = now_ns;
}

WatchdogLinux::WatchdogLinux(std::string_view device, hal::StampNs timeout_ns) noexcept
    : timeout_ns_(timeout_ns) {
    std::snprintf(path_.data(), path_.size(), "%.*s", static_cast<int>(device.size()),
                  device.data());
}

WatchdogLinux::~WatchdogLinux() {
    close();
}

void WatchdogLinux::close() noexcept {
    if (fd_ < 0) return;
    (void)::write(fd_, "V", 1);
    ::close(fd_);
    fd_ = -1;
}

hal::Status WatchdogLinux::open() noexcept {
    if (path_[0] == '\0') return hal::Status::kOk;
    if (fd_ >= 0) return hal::Status::kOk;
    fd_ = ::open(path_.data(), O_WRONLY | O_CLOEXEC);
    if (fd_ < 0) return hal::Status::kIoError;
    int secs = static_cast<int>((timeout_ns_ + hal::kNsPerS - 1) / hal::kNsPerS);
    if (secs < 1) secs = 1;
    if (::ioctl(fd_, WDIOC_SETTIMEOUT, &secs) == 0 || ::ioctl(fd_, WDIOC_GETTIMEOUT, &secs) == 0)
        timeout_ns_ = static_cast<hal::StampNs>(secs) * hal::kNsPerS;  // what the device took
    kick();
    return hal::Status::kOk;
}

void WatchdogLinux::kick() noexcept {
    sd_.ping(monotonic_ns());
    if (fd_ < 0) return;
    int dummy = 0;
    if (::ioctl(fd_, WDIOC_KEEPALIVE, &dummy) == 0 || ::write(fd_, "k", 1) == 1)
        ++kicks_;  // only kicks the device took
    else
        ++failed_kicks_;
}

}  // namespace solar::posix
