// The HAL's interfaces as C++20 concepts: what any board's camera, servo, RC, CAN, clock,
// storage and watchdog must offer. No virtual calls, no heap, no exceptions.
#pragma once

#include <concepts>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "solar/hal/types.hpp"

namespace solar::hal {

// Latest camera frame, non-blocking or with a deadline on the board's clock.
template <class C>
concept Camera = requires(C c, StampNs deadline_ns) {
    { c.try_latest() }
    noexcept->std::same_as<std::optional<Frame>>;
    { c.wait_latest(deadline_ns) }
    noexcept->std::same_as<std::optional<Frame>>;
};

// Steering and throttle outputs; writes are clamped to the channel's calibration.
template <class S>
concept ServoOutput = requires(S s, const S cs, Channel c, PulseUs p) {
    { s.write(c, p) }
    noexcept->std::same_as<Status>;
    { cs.calibration(c) }
    noexcept->std::same_as<const PulseCalibration&>;
    { cs.update_rate_hz() }
    noexcept->std::convertible_to<int>;
};

// The RC receiver: latest pulses, whether there is a signal, which channel is the mode switch.
template <class R>
concept RcInput = requires(R r, const R cr) {
    { r.latest() }
    noexcept->std::same_as<RcSample>;
    { cr.mode_channel() }
    noexcept->std::convertible_to<std::size_t>;
};

// An RC input whose pulses arrive over CAN (an RC bridge node): the app decodes the frames,
// hands each complete sample to feed(), and latest() returns it (stale samples are the app's
// RC timeout).
template <class R>
concept RcFedByCan = RcInput<R> && requires(R r, const RcSample& s) {
    { r.feed(s) }
    noexcept->std::same_as<void>;
};

// A CAN node. receive() never returns this node's own transmissions (SocketCAN's default,
// CAN_RAW_RECV_OWN_MSGS off): a frame with one of our ids is another node's. The transmit
// whitelist is part of the contract: once set, send() refuses other ids (kRejected). An empty
// filter list passes every frame.
template <class B>
concept CanBus = requires(B b, const B cb, const CanFrame& out, CanFrame& in, StampNs timeout_ns,
                          std::span<const CanFilter> filters, std::span<const std::uint32_t> ids) {
    { b.send(out) }
    noexcept->std::same_as<Status>;
    { b.set_tx_whitelist(ids) }
    noexcept->std::same_as<Status>;
    { b.receive(in, timeout_ns) }
    noexcept->std::same_as<Status>;
    { b.set_filters(filters) }
    noexcept->std::same_as<Status>;
    { cb.counters() }
    noexcept->std::same_as<CanCounters>;
    { cb.state() }
    noexcept->std::same_as<BusState>;
};

// Monotonic: never earlier than before (CLOCK_MONOTONIC); the app treats a step back as a fault.
template <class C>
concept Clock = requires(C c, StampNs t) {
    { c.now_ns() }
    noexcept->std::same_as<StampNs>;
    { c.sleep_until(t) }
    noexcept->std::same_as<void>;
};

// Named blobs. write() replaces atomically: a reader sees the old blob or the new one,
// never a mix. read() copies into `out` and returns the blob's size; kOverflow if larger, with
// the blob's first out.size() bytes in `out` (enough to tell what it is from its header).
// begin_write() starts the same replacement without waiting for the medium (a control loop
// must not): `blob` must stay untouched until poll_write() stops answering kNotReady and
// gives the write's result; one write at a time (kNotReady while one is in flight).
template <class S>
concept Storage = requires(S s, std::string_view name, std::span<const std::byte> blob,
                           std::span<std::byte> out, std::size_t& size) {
    { s.write(name, blob) }
    noexcept->std::same_as<Status>;
    { s.begin_write(name, blob) }
    noexcept->std::same_as<Status>;
    { s.poll_write() }
    noexcept->std::same_as<Status>;
    { s.read(name, out, size) }
    noexcept->std::same_as<Status>;
    { s.remove(name) }
    noexcept->std::same_as<Status>;
    { s.rename(name, name) }
    noexcept->std::same_as<Status>;
};

template <class W>
concept Watchdog = requires(W w, const W cw) {
    { w.kick() }
    noexcept->std::same_as<void>;
    { cw.timeout_ns() }
    noexcept->std::same_as<StampNs>;
};

// A board bundles one of each; apps are templates over it.
template <class B>
concept Board = Camera<typename B::Camera> && ServoOutput<typename B::Servo> &&
    RcInput<typename B::Rc> && CanBus<typename B::Can> && Clock<typename B::Clock> &&
    Storage<typename B::Storage> && Watchdog<typename B::Watchdog>;

// Storage names: 1..63 characters of [A-Za-z0-9._-], not starting with '.'.
[[nodiscard]] constexpr bool valid_storage_name(std::string_view name) noexcept {
    if (name.empty() || name.size() > 63 || name.front() == '.') return false;
    for (const char c : name) {
        const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                        (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-';
        if (!ok) return false;
    }
    return true;
}

}  // namespace solar::hal
