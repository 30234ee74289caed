// sd_notify as systemd receives it (a datagram socket at $NOTIFY_SOCKET, path or abstract):
// READY=1, and WATCHDOG=1 at half of $WATCHDOG_USEC however often the loop kicks; and the
// watchdog device's refusals.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "solar/posix/watchdog_linux.hpp"

namespace solar::posix::test {
namespace {

// systemd's end: a datagram socket bound where NOTIFY_SOCKET points.
struct FakeSystemd {
    int fd = -1;
    std::string address;  // as NOTIFY_SOCKET gives it
    explicit FakeSystemd(bool abstract) {
        fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
        sockaddr_un a{};
        a.sun_family = AF_UNIX;
        const std::string name = "solar-notify-" + std::to_string(::getpid());
        socklen_t len = 0;
        if (abstract) {
            address = "@" + name;
            std::memcpy(a.sun_path + 1, name.data(), name.size());
            len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + 1 + name.size());
        } else {
            address = "/tmp/" + name;
            ::unlink(address.c_str());
            std::memcpy(a.sun_path, address.data(), address.size());
            len = static_cast<socklen_t>(sizeof(a));
        }
        EXPECT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&a), len), 0);
    }
    ~FakeSystemd() {
        ::close(fd);
        if (address[0] == '/') ::unlink(address.c_str());
    }
    std::vector<std::string> received() const {
        std::vector<std::string> out;
        char buf[256];
        ssize_t n;
        while ((n = ::recv(fd, buf, sizeof(buf), 0)) > 0)
            out.emplace_back(buf, static_cast<std::size_t>(n));
        return out;
    }
};

TEST(SdNotify, ReadyAndWatchdogPingsAtHalfTheIntervalReachSystemd) {
    for (const bool abstract : {false, true}) {
        FakeSystemd systemd(abstract);
        ::setenv("NOTIFY_SOCKET", systemd.address.c_str(), 1);
        ::setenv("WATCHDOG_USEC", "2000000", 1);  // WatchdogSec=2s
        SdNotify sd;
        ASSERT_TRUE(sd.active());
        EXPECT_EQ(sd.watchdog_ns(), 2 * hal::kNsPerS);
        EXPECT_TRUE(sd.send("READY=1"));
        // A loop kicking every 33 ms for 3 s pings every 1 s.
        for (hal::StampNs t = hal::kNsPerS; t < 4 * hal::kNsPerS; t += 33 * hal::kNsPerMs)
            sd.ping(t);
        const auto got = systemd.received();
        ASSERT_FALSE(got.empty());
        EXPECT_EQ(got.front(), "READY=1");
        EXPECT_EQ(std::count(got.begin(), got.end(), "WATCHDOG=1"), 3)
            << (abstract ? "abstract" : "path");
        ::unsetenv("NOTIFY_SOCKET");
        ::unsetenv("WATCHDOG_USEC");
    }
}

TEST(SdNotify, NotRunBySystemdItDoesNothing) {
    ::unsetenv("NOTIFY_SOCKET");
    SdNotify sd;
    EXPECT_FALSE(sd.active());
    EXPECT_FALSE(sd.send("READY=1"));
}

TEST(WatchdogLinux, AMissingDeviceIsRefusedAndNoneConfiguredKicksNothing) {
    WatchdogLinux missing("/nonexistent/watchdog", 2 * hal::kNsPerS);
    EXPECT_EQ(missing.open(), hal::Status::kIoError);
    missing.kick();
    EXPECT_EQ(missing.kicks(), 0u);  // nothing took it
    WatchdogLinux none("", 2 * hal::kNsPerS);
    EXPECT_EQ(none.open(), hal::Status::kOk);
    EXPECT_FALSE(none.device_open());
}

}  // namespace
}  // namespace solar::posix::test
