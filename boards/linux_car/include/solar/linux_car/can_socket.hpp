// A CAN node on a SocketCAN interface (can0, vcan0): raw socket, kernel receive filters, error
// frames tracked into the bus state, driver timestamps (SO_TIMESTAMPNS, made monotonic), the
// kernel's drop counter (SO_RXQ_OVFL), a transmit whitelist, and reopening after the interface
// went down.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include "solar/hal/interfaces.hpp"

namespace solar::linux_car {

class CanSocket {
public:
    explicit CanSocket(std::string_view iface) noexcept;
    ~CanSocket();
    CanSocket(const CanSocket&) = delete;
    CanSocket& operator=(const CanSocket&) = delete;

    // kNotFound: no such interface; kIoError: the socket could not be set up.
    hal::Status open() noexcept;
    hal::Status send(const hal::CanFrame& f) noexcept;
    // Waits up to timeout_ns (0: only what is already there) for a data frame; error frames
    // met meanwhile update state() and counters() and are not returned.
    hal::Status receive(hal::CanFrame& f, hal::StampNs timeout_ns) noexcept;
    hal::Status set_filters(std::span<const hal::CanFilter> filters) noexcept;
    hal::Status set_tx_whitelist(std::span<const std::uint32_t> ids) noexcept;
    [[nodiscard]] hal::CanCounters counters() const noexcept { return counters_; }
    [[nodiscard]] hal::BusState state() const noexcept { return state_; }
    [[nodiscard]] std::uint32_t reopens() const noexcept { return reopens_; }
    [[nodiscard]] std::string_view iface() const noexcept { return iface_.data(); }

    static constexpr std::size_t kMaxFilters = 16, kMaxTxIds = 16;

private:
    void on_error_frame(std::uint32_t can_id, const std::uint8_t* data) noexcept;
    bool reopen_if_due() noexcept;
    hal::Status apply_filters() noexcept;

    std::array<char, 16> iface_{};
    int fd_ = -1;
    hal::CanCounters counters_{};
    hal::BusState state_ = hal::BusState::kActive;
    std::array<hal::CanFilter, kMaxFilters> filters_{};
    std::size_t n_filters_ = 0;
    std::array<std::uint32_t, kMaxTxIds> tx_ids_{};
    std::size_t n_tx_ids_ = 0;
    bool whitelist_set_ = false;
    std::uint32_t kernel_drops_ = 0, reopens_ = 0;
    hal::StampNs last_open_try_ns_ = 0;
};
static_assert(hal::CanBus<CanSocket>);

}  // namespace solar::linux_car
