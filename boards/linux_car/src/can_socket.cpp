// CanSocket: SocketCAN (Documentation/networking/can.rst): CAN_RAW with CAN_RAW_FILTER,
// CAN_RAW_ERR_FILTER, SO_TIMESTAMPNS and SO_RXQ_OVFL; recvmsg for the ancillary data.
#include "solar/linux_car/can_socket.hpp"

#include "solar/posix/clock_monotonic.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace solar::linux_car {
namespace {
using posix::monotonic_ns;
hal::StampNs realtime_ns() noexcept {
    timespec t{};
    ::clock_gettime(CLOCK_REALTIME, &t);
    return static_cast<hal::StampNs>(t.tv_sec) * hal::kNsPerS + t.tv_nsec;
}
}  // namespace

CanSocket::CanSocket(std::string_view iface) noexcept {
    std::snprintf(iface_.data(), iface_.size(), "%.*s", static_cast<int>(iface.size()),
                  iface.data());
}

CanSocket::~CanSocket() {
    if (fd_ >= 0) ::close(fd_);
}

hal::Status CanSocket::open() noexcept {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    last_open_try_ns_ = monotonic_ns();
    const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (fd < 0) return hal::Status::kIoError;
    ifreq ifr{};
    std::snprintf(ifr.ifr_name, sizeof(ifr.ifr_name), "%s", iface_.data());
    if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
        ::close(fd);
        return hal::Status::kNotFound;
    }
    // Controller problems, bus-off, restarts, protocol errors, lost arbitration and ACK errors.
    const can_err_mask_t err_mask = CAN_ERR_TX_TIMEOUT | CAN_ERR_LOSTARB | CAN_ERR_CRTL |
                                    CAN_ERR_PROT | CAN_ERR_TRX | CAN_ERR_ACK | CAN_ERR_BUSOFF |
                                    CAN_ERR_BUSERROR | CAN_ERR_RESTARTED;
    const int on = 1;
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask)) < 0 ||
        ::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on)) < 0 ||
        ::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof(on)) < 0 ||
        ::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) < 0) {
        ::close(fd);
        return hal::Status::kIoError;
    }
    fd_ = fd;
    kernel_drops_ = 0;
    state_ = hal::BusState::kActive;
    return apply_filters();
}

bool CanSocket::reopen_if_due() noexcept {
    if (fd_ >= 0) return true;
    if (monotonic_ns() - last_open_try_ns_ < hal::kNsPerS / 2) return false;
    const bool ok = open() == hal::Status::kOk;
    if (ok) ++reopens_;
    return ok;
}

hal::Status CanSocket::apply_filters() noexcept {
    if (fd_ < 0) return hal::Status::kOk;  // applied when it opens
    std::array<can_filter, kMaxFilters> k{};
    // hal::CanFilter is for standard (11-bit) data frames: the kernel is told to match the
    // frame-format and remote-request flags too, so an extended id with the same low bits or a
    // remote request does not pass.
    for (std::size_t i = 0; i < n_filters_; ++i) {
        k[i].can_id = filters_[i].id & CAN_SFF_MASK;
        k[i].can_mask = (filters_[i].mask & CAN_SFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG;
    }
    if (n_filters_ == 0) k[0] = can_filter{0, 0};  // every frame
    const std::size_t n = n_filters_ == 0 ? 1 : n_filters_;
    return ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, k.data(),
                        static_cast<socklen_t>(n * sizeof(can_filter))) == 0
               ? hal::Status::kOk
               : hal::Status::kIoError;
}

hal::Status CanSocket::set_filters(std::span<const hal::CanFilter> filters) noexcept {
    if (filters.size() > kMaxFilters) return hal::Status::kInvalidArgument;
    for (std::size_t i = 0; i < filters.size(); ++i) filters_[i] = filters[i];
    n_filters_ = filters.size();
    return apply_filters();
}

hal::Status CanSocket::set_tx_whitelist(std::span<const std::uint32_t> ids) noexcept {
    if (ids.size() > kMaxTxIds) return hal::Status::kInvalidArgument;
    for (std::size_t i = 0; i < ids.size(); ++i) tx_ids_[i] = ids[i];
    n_tx_ids_ = ids.size();
    whitelist_set_ = true;
    return hal::Status::kOk;
}

hal::Status CanSocket::send(const hal::CanFrame& f) noexcept {
    if (f.dlc > 8) {
        ++counters_.tx_errors;
        return hal::Status::kInvalidArgument;
    }
    if (whitelist_set_) {
        bool listed = false;
        // The whitelist holds standard ids: an extended frame is never on it.
        for (std::size_t i = 0; i < n_tx_ids_; ++i)
            listed = listed || (!f.extended && tx_ids_[i] == f.id);
        if (!listed) {
            ++counters_.tx_errors;
            return hal::Status::kRejected;
        }
    }
    if (state_ == hal::BusState::kBusOff) {
        ++counters_.tx_errors;
        return hal::Status::kBusOff;
    }
    if (!reopen_if_due()) {
        ++counters_.tx_errors;
        return hal::Status::kIoError;
    }
    can_frame k{};
    k.can_id = f.extended ? (f.id & CAN_EFF_MASK) | CAN_EFF_FLAG : f.id & CAN_SFF_MASK;
    k.len = f.dlc;
    std::memcpy(k.data, f.data.data(), f.dlc);
    const ssize_t n = ::write(fd_, &k, sizeof(k));
    if (n == static_cast<ssize_t>(sizeof(k))) {
        ++counters_.tx_frames;
        return hal::Status::kOk;
    }
    ++counters_.tx_errors;
    if (errno == ENOBUFS || errno == EAGAIN) return hal::Status::kOverflow;  // queue full
    if (errno == ENETDOWN || errno == ENXIO || errno == ENODEV) {
        ::close(fd_);  // the interface went down: reopened on a later call
        fd_ = -1;
    }
    return hal::Status::kIoError;
}

void CanSocket::on_error_frame(std::uint32_t can_id, const std::uint8_t* data) noexcept {
    ++counters_.bus_errors;
    if (can_id & CAN_ERR_BUSOFF) {
        state_ = hal::BusState::kBusOff;
        return;
    }
    if (can_id & CAN_ERR_RESTARTED) state_ = hal::BusState::kActive;
    if (can_id & CAN_ERR_CRTL) {
        const std::uint8_t c = data[1];
        if (c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE))
            state_ = hal::BusState::kPassive;
        else if (c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING))
            state_ = hal::BusState::kWarning;
        else if (c & 0x40)  // CAN_ERR_CRTL_ACTIVE (kernel 5.x+): back to error-active
            state_ = hal::BusState::kActive;
        if (c & (CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW)) ++counters_.rx_overrun;
    }
}

hal::Status CanSocket::receive(hal::CanFrame& f, hal::StampNs timeout_ns) noexcept {
    if (!reopen_if_due()) return hal::Status::kIoError;
    const hal::StampNs until = monotonic_ns() + (timeout_ns > 0 ? timeout_ns : 0);
    while (true) {
        can_frame k{};
        iovec iov{&k, sizeof(k)};
        alignas(cmsghdr) std::array<char, CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(4)> ctrl{};
        msghdr msg{};
        msg.msg_iov = &iov;
        msg.msg_iovlen = 1;
        msg.msg_control = ctrl.data();
        msg.msg_controllen = ctrl.size();
        const ssize_t n = ::recvmsg(fd_, &msg, 0);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
            const hal::StampNs left = until - monotonic_ns();
            if (left <= 0) return timeout_ns > 0 ? hal::Status::kTimeout : hal::Status::kNotReady;
            pollfd p{fd_, POLLIN, 0};
            const int ms = static_cast<int>((left + hal::kNsPerMs - 1) / hal::kNsPerMs);
            if (::poll(&p, 1, ms) < 0 && errno != EINTR) return hal::Status::kIoError;
            continue;
        }
        if (n < 0) {
            if (errno == ENETDOWN || errno == ENXIO || errno == ENODEV) {
                ::close(fd_);
                fd_ = -1;
            }
            return hal::Status::kIoError;
        }
        if (n != static_cast<ssize_t>(sizeof(k))) continue;  // CAN FD or short: not ours
        hal::StampNs stamp = monotonic_ns();
        for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
            if (c->cmsg_level != SOL_SOCKET) continue;
            if (c->cmsg_type == SO_TIMESTAMPNS) {
                // The socket's stamp is CLOCK_REALTIME; the HAL's is monotonic: shift it by how
                // long ago it was.
                timespec ts{};
                std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
                const hal::StampNs real =
                    static_cast<hal::StampNs>(ts.tv_sec) * hal::kNsPerS + ts.tv_nsec;
                const hal::StampNs age = realtime_ns() - real;
                if (age >= 0 && age < 10 * hal::kNsPerS) stamp -= age;
            } else if (c->cmsg_type == SO_RXQ_OVFL) {
                std::uint32_t drops = 0;
                std::memcpy(&drops, CMSG_DATA(c), sizeof(drops));
                counters_.rx_overrun += drops - kernel_drops_;
                kernel_drops_ = drops;
            }
        }
        if (k.can_id & CAN_ERR_FLAG) {
            on_error_frame(k.can_id & CAN_ERR_MASK, k.data);
            continue;
        }
        if (k.can_id & CAN_RTR_FLAG) continue;  // remote requests carry no data for us
        f.extended = (k.can_id & CAN_EFF_FLAG) != 0;
        f.id = k.can_id & (f.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
        f.dlc = k.len > 8 ? 8 : k.len;
        f.data.fill(0);
        std::memcpy(f.data.data(), k.data, f.dlc);
        f.stamp_ns = stamp;
        ++counters_.rx_frames;
        return hal::Status::kOk;
    }
}

}  // namespace solar::linux_car
