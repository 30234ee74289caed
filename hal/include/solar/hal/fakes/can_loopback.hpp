// An in-process CAN bus seen from one node: inject() is another node's frame; what the node
// sends is counted and, only if built to hear its own (as CAN_RAW_RECV_OWN_MSGS), comes back
// through the filters. Used as the fake in unit tests and as host_sim's bus. No heap.
#pragma once

#include <array>
#include <cstddef>
#include <span>

#include "solar/hal/types.hpp"

namespace solar::hal {

template <std::size_t QueueCapacity = 64, std::size_t MaxFilters = 8, std::size_t MaxTxIds = 16>
class CanLoopback {
public:
    explicit CanLoopback(bool hear_own = false) noexcept : hear_own_(hear_own) {}
    // Sends onto the bus. With a transmit whitelist set, other ids are refused (kRejected).
    Status send(const CanFrame& f) noexcept {
        if (state_ == BusState::kBusOff) {
            ++counters_.tx_errors;
            return Status::kBusOff;
        }
        if (f.dlc > 8 || (!f.extended && f.id > 0x7FF) || f.id > 0x1FFFFFFF) {
            ++counters_.tx_errors;
            return Status::kInvalidArgument;
        }
        if (n_tx_ids_ > 0 && !on_whitelist(f.id)) {
            ++counters_.tx_errors;
            return Status::kRejected;
        }
        ++counters_.tx_frames;
        if (hear_own_) deliver(f);
        return Status::kOk;
    }
    // A frame from another node on the bus (the test, the simulator, an RC bridge).
    void inject(const CanFrame& f) noexcept { deliver(f); }

    // Pops the oldest accepted frame; kTimeout if none (a loopback never waits).
    Status receive(CanFrame& out, StampNs /*timeout_ns*/) noexcept {
        if (count_ == 0) return Status::kTimeout;
        out = queue_[head_];
        head_ = (head_ + 1) % QueueCapacity;
        --count_;
        return Status::kOk;
    }
    // Replaces the receive filters; an empty list accepts every frame.
    Status set_filters(std::span<const CanFilter> filters) noexcept {
        if (filters.size() > MaxFilters) return Status::kInvalidArgument;
        n_filters_ = filters.size();
        for (std::size_t i = 0; i < n_filters_; ++i) filters_[i] = filters[i];
        return Status::kOk;
    }
    // Ids this node may transmit; an empty list allows any.
    Status set_tx_whitelist(std::span<const std::uint32_t> ids) noexcept {
        if (ids.size() > MaxTxIds) return Status::kInvalidArgument;
        n_tx_ids_ = ids.size();
        for (std::size_t i = 0; i < n_tx_ids_; ++i) tx_ids_[i] = ids[i];
        return Status::kOk;
    }
    [[nodiscard]] CanCounters counters() const noexcept { return counters_; }
    [[nodiscard]] BusState state() const noexcept { return state_; }
    void set_state(BusState s) noexcept {
        if (s == BusState::kBusOff && state_ != BusState::kBusOff) ++counters_.bus_errors;
        state_ = s;
    }
    [[nodiscard]] std::size_t pending() const noexcept { return count_; }

private:
    [[nodiscard]] bool on_whitelist(std::uint32_t id) const noexcept {
        for (std::size_t i = 0; i < n_tx_ids_; ++i)
            if (tx_ids_[i] == id) return true;
        return false;
    }
    [[nodiscard]] bool accepted(std::uint32_t id) const noexcept {
        if (n_filters_ == 0) return true;
        for (std::size_t i = 0; i < n_filters_; ++i)
            if (filters_[i].accepts(id)) return true;
        return false;
    }
    void deliver(const CanFrame& f) noexcept {
        if (!accepted(f.id)) {
            ++counters_.rx_filtered;
            return;
        }
        if (count_ == QueueCapacity) {
            ++counters_.rx_overrun;
            return;
        }
        queue_[(head_ + count_) % QueueCapacity] = f;
        ++count_;
        ++counters_.rx_frames;
    }

    std::array<CanFrame, QueueCapacity> queue_{};
    std::size_t head_ = 0;
    std::size_t count_ = 0;
    std::array<CanFilter, MaxFilters> filters_{};
    std::size_t n_filters_ = 0;
    std::array<std::uint32_t, MaxTxIds> tx_ids_{};
    std::size_t n_tx_ids_ = 0;
    CanCounters counters_{};
    BusState state_ = BusState::kActive;
    bool hear_own_;
};

}  // namespace solar::hal
