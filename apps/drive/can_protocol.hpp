// The drive app's CAN protocol (apps/drive/solar.dbc in code): signal tables, pack/unpack,
// a receiver that drops and counts unknown ids, wrong lengths and skipped counters, and the
// candump -L line format for logging.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <span>
#include <string_view>

#include "solar/hal/types.hpp"

namespace solar::drive::can {

// A signal as the DBC states it: little-endian (Intel) bit position and length.
struct Signal {
    std::string_view name;
    std::uint8_t start;
    std::uint8_t length;
    bool is_signed;
    double factor;
    double offset;
    double min;
    double max;
};

struct Message {
    std::string_view name;
    std::uint32_t id;
    std::uint8_t dlc;
    bool inbound;  // received by the car (true) or sent by it
    std::span<const Signal> signals;
};

inline constexpr std::uint32_t kIdCommand = 0x100, kIdHeartbeat = 0x101, kIdTelemetry = 0x200,
                               kIdStatus = 0x201, kIdRcBridgeA = 0x300, kIdRcBridgeB = 0x301;

inline constexpr std::array<Signal, 6> kCommandSignals{{
    {"ARM_REQUEST", 0, 2, false, 1, 0, 0, 2},
    {"MODE_REQUEST", 2, 3, false, 1, 0, 0, 4},
    {"ROUTE_PRIOR", 5, 2, false, 1, 0, 0, 3},
    {"SPEED_LIMIT", 8, 8, false, 0.02, 0, 0, 5.1},
    {"FEEDBACK", 16, 2, false, 1, 0, 0, 2},
    {"CMD_COUNTER", 24, 4, false, 1, 0, 0, 15},
}};
inline constexpr std::array<Signal, 1> kHeartbeatSignals{
    {{"HB_COUNTER", 0, 8, false, 1, 0, 0, 255}}};
inline constexpr std::array<Signal, 10> kTelemetrySignals{{
    {"STEER_CMD", 0, 16, true, 0.0001, 0, -3.2768, 3.2767},
    {"THROTTLE_CMD", 16, 8, false, 0.004, 0, 0, 1.02},
    {"EVIDENCE", 24, 16, false, 0.01, 0, 0, 655.35},
    {"COHERENCE", 40, 8, false, 0.004, 0, 0, 1.02},
    {"DRIVE_MODE", 48, 4, false, 1, 0, 0, 15},
    {"NEEDS_SUPERVISION", 52, 1, false, 1, 0, 0, 1},
    {"FAILSAFE_ACTIVE", 53, 1, false, 1, 0, 0, 1},
    {"ARMED", 54, 1, false, 1, 0, 0, 1},
    {"OVERRIDE_ACTIVE", 55, 1, false, 1, 0, 0, 1},
    {"TLM_COUNTER", 56, 8, false, 1, 0, 0, 255},
}};
inline constexpr std::array<Signal, 4> kStatusSignals{{
    {"LOOP_TIME", 0, 16, false, 1, 0, 0, 65535},
    {"FAILSAFE_CAUSE", 16, 4, false, 1, 0, 0, 15},
    {"MATCH", 24, 8, false, 0.004, 0, 0, 1.02},
    {"CAN_DROPPED", 32, 16, false, 1, 0, 0, 65535},
}};
inline constexpr std::array<Signal, 4> kRcBridgeASignals{{
    {"RC_CH1", 0, 16, false, 1, 0, 0, 65535},
    {"RC_CH2", 16, 16, false, 1, 0, 0, 65535},
    {"RC_CH3", 32, 16, false, 1, 0, 0, 65535},
    {"RC_CH4", 48, 16, false, 1, 0, 0, 65535},
}};
inline constexpr std::array<Signal, 5> kRcBridgeBSignals{{
    {"RC_CH5", 0, 16, false, 1, 0, 0, 65535},
    {"RC_CH6", 16, 16, false, 1, 0, 0, 65535},
    {"RC_CH7", 32, 16, false, 1, 0, 0, 65535},
    {"RC_VALID", 48, 1, false, 1, 0, 0, 1},
    {"RC_COUNTER", 56, 8, false, 1, 0, 0, 255},
}};

inline constexpr std::array<Message, 6> kMessages{{
    {"SOLAR_CMD", kIdCommand, 4, true, kCommandSignals},
    {"SOLAR_HEARTBEAT", kIdHeartbeat, 1, true, kHeartbeatSignals},
    {"SOLAR_TELEMETRY", kIdTelemetry, 8, false, kTelemetrySignals},
    {"SOLAR_STATUS", kIdStatus, 6, false, kStatusSignals},
    {"RC_BRIDGE_A", kIdRcBridgeA, 8, true, kRcBridgeASignals},
    {"RC_BRIDGE_B", kIdRcBridgeB, 8, true, kRcBridgeBSignals},
}};

[[nodiscard]] constexpr const Message* find_message(std::uint32_t id) noexcept {
    for (const Message& m : kMessages)
        if (m.id == id) return &m;
    return nullptr;
}

// Physical value of a signal in a frame.
[[nodiscard]] inline double get(const hal::CanFrame& f, const Signal& s) noexcept {
    std::uint64_t raw = 0;
    for (int b = 7; b >= 0; --b) raw = (raw << 8) | f.data[static_cast<std::size_t>(b)];
    std::uint64_t v = (raw >> s.start) & (s.length == 64 ? ~0ULL : ((1ULL << s.length) - 1));
    double x = static_cast<double>(v);
    if (s.is_signed && (v >> (s.length - 1)) & 1ULL) x -= static_cast<double>(1ULL << s.length);
    return x * s.factor + s.offset;
}

// Writes a physical value (clamped to the signal's range, rounded to its resolution).
inline void set(hal::CanFrame& f, const Signal& s, double physical) noexcept {
    if (!(physical == physical)) physical = 0;  // NaN packs as zero
    physical = physical < s.min ? s.min : (physical > s.max ? s.max : physical);
    const double scaled = std::round((physical - s.offset) / s.factor);
    const auto raw_signed = static_cast<std::int64_t>(scaled);
    const std::uint64_t mask = s.length == 64 ? ~0ULL : ((1ULL << s.length) - 1);
    const std::uint64_t v = static_cast<std::uint64_t>(raw_signed) & mask;
    std::uint64_t raw = 0;
    for (int b = 7; b >= 0; --b) raw = (raw << 8) | f.data[static_cast<std::size_t>(b)];
    raw = (raw & ~(mask << s.start)) | (v << s.start);
    for (std::size_t b = 0; b < 8; ++b) f.data[b] = static_cast<std::uint8_t>(raw >> (8 * b));
}

// ---- typed messages ----------------------------------------------------------------------

enum class ArmRequest : std::uint8_t { kNone = 0, kArm = 1, kDisarm = 2 };
enum class ModeRequest : std::uint8_t {
    kKeep = 0,
    kTeach = 1,
    kAutoSteer = 2,
    kAutoFull = 3,
    kDisarmed = 4
};
enum class RoutePrior : std::uint8_t { kNone = 0, kLeft = 1, kStraight = 2, kRight = 3 };
enum class Feedback : std::uint8_t { kNone = 0, kGood = 1, kBad = 2 };

struct Command {
    ArmRequest arm = ArmRequest::kNone;
    ModeRequest mode = ModeRequest::kKeep;
    RoutePrior route = RoutePrior::kNone;
    double speed_limit_mps = 0;  // for the car's own throttle; 0 stands it still
    Feedback feedback = Feedback::kNone;
    std::uint8_t counter = 0;
};

struct Telemetry {
    double steer_rad = 0;
    double throttle = 0;  // 0..1
    double evidence = 0;
    double coherence = 0;
    std::uint8_t mode = 0;
    bool needs_supervision = false, failsafe = false, armed = false, override_active = false;
    std::uint8_t counter = 0;
};

struct Status {
    double loop_time_us = 0;
    std::uint8_t failsafe_cause = 0;
    double match = 0;
    double can_dropped = 0;
};

struct RcBridge {
    std::array<hal::PulseUs, 7> pulse{};
    bool valid = false;
    std::uint8_t counter = 0;
};

[[nodiscard]] inline hal::CanFrame frame_for(std::uint32_t id) noexcept {
    hal::CanFrame f;
    f.id = id;
    const Message* m = find_message(id);
    f.dlc = m ? m->dlc : 0;
    return f;
}

[[nodiscard]] inline hal::CanFrame pack(const Command& c) noexcept {
    hal::CanFrame f = frame_for(kIdCommand);
    const auto& s = kCommandSignals;
    set(f, s[0], static_cast<double>(c.arm));
    set(f, s[1], static_cast<double>(c.mode));
    set(f, s[2], static_cast<double>(c.route));
    set(f, s[3], c.speed_limit_mps);
    set(f, s[4], static_cast<double>(c.feedback));
    set(f, s[5], c.counter & 15);
    return f;
}
[[nodiscard]] inline Command unpack_command(const hal::CanFrame& f) noexcept {
    const auto& s = kCommandSignals;
    Command c;
    c.arm = static_cast<ArmRequest>(static_cast<int>(get(f, s[0])));
    c.mode = static_cast<ModeRequest>(static_cast<int>(get(f, s[1])));
    c.route = static_cast<RoutePrior>(static_cast<int>(get(f, s[2])));
    c.speed_limit_mps = get(f, s[3]);
    c.feedback = static_cast<Feedback>(static_cast<int>(get(f, s[4])));
    c.counter = static_cast<std::uint8_t>(get(f, s[5]));
    return c;
}

[[nodiscard]] inline hal::CanFrame pack(const Telemetry& t) noexcept {
    hal::CanFrame f = frame_for(kIdTelemetry);
    const auto& s = kTelemetrySignals;
    set(f, s[0], t.steer_rad);
    set(f, s[1], t.throttle);
    set(f, s[2], t.evidence);
    set(f, s[3], t.coherence);
    set(f, s[4], t.mode);
    set(f, s[5], t.needs_supervision);
    set(f, s[6], t.failsafe);
    set(f, s[7], t.armed);
    set(f, s[8], t.override_active);
    set(f, s[9], t.counter);
    return f;
}
[[nodiscard]] inline Telemetry unpack_telemetry(const hal::CanFrame& f) noexcept {
    const auto& s = kTelemetrySignals;
    Telemetry t;
    t.steer_rad = get(f, s[0]);
    t.throttle = get(f, s[1]);
    t.evidence = get(f, s[2]);
    t.coherence = get(f, s[3]);
    t.mode = static_cast<std::uint8_t>(get(f, s[4]));
    t.needs_supervision = get(f, s[5]) != 0;
    t.failsafe = get(f, s[6]) != 0;
    t.armed = get(f, s[7]) != 0;
    t.override_active = get(f, s[8]) != 0;
    t.counter = static_cast<std::uint8_t>(get(f, s[9]));
    return t;
}

[[nodiscard]] inline hal::CanFrame pack(const Status& st) noexcept {
    hal::CanFrame f = frame_for(kIdStatus);
    const auto& s = kStatusSignals;
    set(f, s[0], st.loop_time_us);
    set(f, s[1], st.failsafe_cause);
    set(f, s[2], st.match);
    set(f, s[3], st.can_dropped);
    return f;
}

[[nodiscard]] inline Status unpack_status(const hal::CanFrame& f) noexcept {
    const auto& s = kStatusSignals;
    Status st;
    st.loop_time_us = get(f, s[0]);
    st.failsafe_cause = static_cast<std::uint8_t>(get(f, s[1]));
    st.match = get(f, s[2]);
    st.can_dropped = get(f, s[3]);
    return st;
}

// The RC bridge sends both frames; channels 1-4 come in A, 5-7 and the flags in B.
[[nodiscard]] inline std::array<hal::CanFrame, 2> pack(const RcBridge& rc) noexcept {
    std::array<hal::CanFrame, 2> out{frame_for(kIdRcBridgeA), frame_for(kIdRcBridgeB)};
    for (std::size_t i = 0; i < 4; ++i) set(out[0], kRcBridgeASignals[i], rc.pulse[i].us);
    for (std::size_t i = 0; i < 3; ++i) set(out[1], kRcBridgeBSignals[i], rc.pulse[4 + i].us);
    set(out[1], kRcBridgeBSignals[3], rc.valid);
    set(out[1], kRcBridgeBSignals[4], rc.counter);
    return out;
}

// ---- receiving ---------------------------------------------------------------------------

struct RxCounters {
    std::uint32_t accepted = 0;
    std::uint32_t unknown_id = 0;   // not a message of the protocol
    std::uint32_t own_id = 0;       // one of the car's own outbound ids, sent by another node
    std::uint32_t bad_length = 0;   // dlc differs from the DBC
    std::uint32_t bad_counter = 0;  // its counter did not advance as CounterCheck needs
    std::uint32_t bad_value = 0;    // an enum signal outside its defined values
    [[nodiscard]] std::uint32_t dropped() const noexcept {
        return unknown_id + own_id + bad_length + bad_counter + bad_value;
    }
};

// A message's rolling counter: a frame counts when the stream has advanced by one `needed`
// times in a row up to it. Commands need two (the first frames after boot prove only that the
// sender counts, and a stray frame is not adopted as the new sequence); heartbeats and the RC
// bridge need one (what matters there is that the counter moves: a stuck sender repeats it).
class CounterCheck {
public:
    constexpr CounterCheck(std::uint8_t mask, int needed) noexcept : mask_(mask), needed_(needed) {}
    bool in_sequence(std::uint8_t counter) noexcept {
        const bool next = have_ && counter == ((last_ + 1) & mask_);
        streak_ = next ? (streak_ < needed_ ? streak_ + 1 : needed_) : 0;
        last_ = counter;
        have_ = true;
        return streak_ >= needed_;
    }

private:
    std::uint8_t mask_;
    int needed_;
    std::uint8_t last_ = 0;
    int streak_ = 0;
    bool have_ = false;
};

// Checks every inbound frame; only frames that pass reach the app. A disarm is honoured from
// any well-formed command frame, whatever its counter (kDisarm: only its disarm may be used).
class Receiver {
public:
    enum class Kind : std::uint8_t {
        kDropped,
        kCommand,
        kDisarm,
        kHeartbeat,
        kRcBridgeA,
        kRcBridgeB
    };

    Kind accept(const hal::CanFrame& f, Command& command) noexcept {
        const Message* m = f.extended ? nullptr : find_message(f.id);
        if (!m) {
            ++counters_.unknown_id;
            return Kind::kDropped;
        }
        if (!m->inbound) {
            ++counters_.own_id;
            return Kind::kDropped;
        }
        if (f.dlc != m->dlc) {
            ++counters_.bad_length;
            return Kind::kDropped;
        }
        if (f.id == kIdCommand) {
            const Command c = unpack_command(f);
            const bool disarm = c.arm == ArmRequest::kDisarm || c.mode == ModeRequest::kDisarmed;
            if (static_cast<int>(c.arm) > 2 || static_cast<int>(c.mode) > 4 ||
                static_cast<int>(c.feedback) > 2) {
                ++counters_.bad_value;
                return disarm ? Kind::kDisarm : Kind::kDropped;  // the disarm still stands
            }
            const bool trusted = commands_.in_sequence(c.counter);
            command = c;
            if (!trusted) {
                if (disarm) {
                    ++counters_.accepted;
                    return Kind::kDisarm;
                }
                ++counters_.bad_counter;
                return Kind::kDropped;
            }
            ++counters_.accepted;
            return Kind::kCommand;
        }
        if (f.id == kIdHeartbeat && !heartbeats_.in_sequence(f.data[0])) {
            ++counters_.bad_counter;
            return Kind::kDropped;
        }
        if (f.id == kIdRcBridgeB && !bridge_.in_sequence(f.data[7])) {
            ++counters_.bad_counter;
            return Kind::kDropped;
        }
        ++counters_.accepted;
        if (f.id == kIdHeartbeat) return Kind::kHeartbeat;
        return f.id == kIdRcBridgeA ? Kind::kRcBridgeA : Kind::kRcBridgeB;
    }
    [[nodiscard]] const RxCounters& counters() const noexcept { return counters_; }

private:
    RxCounters counters_{};
    CounterCheck commands_{15, 2}, heartbeats_{255, 1}, bridge_{255, 1};
};

// One candump -L line: "(1700000000.123456) can0 100#0102030405060708\n". `out` needs
// kCandumpLineMax + iface.size() bytes; returns the length written, 0 if `out` is smaller.
inline constexpr std::size_t kCandumpLineMax = 64;
inline std::size_t format_candump(const hal::CanFrame& f, std::string_view iface, char* out,
                                  std::size_t n) noexcept {
    if (n < kCandumpLineMax + iface.size()) return 0;
    const long long sec = f.stamp_ns / hal::kNsPerS;
    const long long usec = (f.stamp_ns % hal::kNsPerS) / 1000;
    int w = f.extended ? std::snprintf(out, n, "(%lld.%06lld) %.*s %08X#", sec, usec,
                                       static_cast<int>(iface.size()), iface.data(), f.id)
                       : std::snprintf(out, n, "(%lld.%06lld) %.*s %03X#", sec, usec,
                                       static_cast<int>(iface.size()), iface.data(), f.id);
    if (w < 0) return 0;
    for (std::size_t i = 0; i < f.dlc && i < 8; ++i)
        w += std::snprintf(out + w, n - static_cast<std::size_t>(w), "%02X", f.data[i]);
    out[w++] = '\n';
    out[w] = '\0';
    return static_cast<std::size_t>(w);
}

}  // namespace solar::drive::can
