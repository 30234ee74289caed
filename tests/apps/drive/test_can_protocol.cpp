// The CAN protocol in code matches apps/drive/solar.dbc; every signal round-trips over its
// range; bad frames are counted and dropped; candump -L lines are exact.
#include <gtest/gtest.h>

#include <cstdio>
#include <drive/can_protocol.hpp>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>

namespace solar::drive::can {
namespace {

struct DbcSignal {
    int start, length;
    bool little_endian, is_signed;
    double factor, offset, min, max;
};
struct DbcMessage {
    std::uint32_t id;
    int dlc;
    std::map<std::string, DbcSignal> signals;
};

// Reads the BO_ and SG_ lines of a DBC file (the subset this protocol uses).
std::map<std::string, DbcMessage> read_dbc(const std::string& path) {
    std::ifstream in(path);
    EXPECT_TRUE(in.good()) << path;
    std::map<std::string, DbcMessage> out;
    std::string line, current;
    while (std::getline(in, line)) {
        unsigned id = 0;
        int dlc = 0, start = 0, length = 0;
        char name[64] = {}, order = 0, sign = 0;
        double factor = 0, offset = 0, lo = 0, hi = 0;
        if (std::sscanf(line.c_str(), "BO_ %u %63[^:]: %d", &id, name, &dlc) == 3) {
            current = name;
            out[current] = {id, dlc, {}};
        } else if (!current.empty() &&
                   std::sscanf(line.c_str(), " SG_ %63s : %d|%d@%c%c (%lf,%lf) [%lf|%lf]", name,
                               &start, &length, &order, &sign, &factor, &offset, &lo, &hi) == 9) {
            out[current].signals[name] = {start,  length, order == '1', sign == '-',
                                          factor, offset, lo,           hi};
        }
    }
    return out;
}

TEST(CanProtocol, TablesMatchTheDbcFile) {
    const auto dbc = read_dbc(SOLAR_DBC_FILE);
    ASSERT_EQ(dbc.size(), kMessages.size());
    for (const Message& msg : kMessages) {
        const auto it = dbc.find(std::string(msg.name));
        ASSERT_NE(it, dbc.end()) << msg.name;
        EXPECT_EQ(it->second.id, msg.id) << msg.name;
        EXPECT_EQ(it->second.dlc, msg.dlc) << msg.name;
        EXPECT_EQ(it->second.signals.size(), msg.signals.size()) << msg.name;
        for (const Signal& s : msg.signals) {
            const auto sit = it->second.signals.find(std::string(s.name));
            ASSERT_NE(sit, it->second.signals.end()) << s.name;
            const DbcSignal& d = sit->second;
            EXPECT_TRUE(d.little_endian) << s.name;
            EXPECT_EQ(d.start, s.start) << s.name;
            EXPECT_EQ(d.length, s.length) << s.name;
            EXPECT_EQ(d.is_signed, s.is_signed) << s.name;
            EXPECT_DOUBLE_EQ(d.factor, s.factor) << s.name;
            EXPECT_DOUBLE_EQ(d.offset, s.offset) << s.name;
            EXPECT_DOUBLE_EQ(d.min, s.min) << s.name;
            EXPECT_DOUBLE_EQ(d.max, s.max) << s.name;
            EXPECT_LE(s.start + s.length, msg.dlc * 8) << s.name << " does not fit the frame";
        }
    }
}

TEST(CanProtocol, EverySignalRoundTripsOverItsRangeWithoutDisturbingTheOthers) {
    std::mt19937_64 rng(9);
    for (const Message& msg : kMessages) {
        for (int trial = 0; trial < 200; ++trial) {
            hal::CanFrame f = frame_for(msg.id);
            std::vector<double> want;
            for (const Signal& s : msg.signals) {
                double v;
                if (trial == 0)
                    v = s.min;
                else if (trial == 1)
                    v = s.max;
                else
                    v = std::uniform_real_distribution<double>(s.min, s.max)(rng);
                set(f, s, v);
                want.push_back(v);
            }
            for (std::size_t i = 0; i < msg.signals.size(); ++i)
                EXPECT_NEAR(get(f, msg.signals[i]), want[i], msg.signals[i].factor / 2 + 1e-9)
                    << msg.name << "." << msg.signals[i].name;
        }
    }
    // Out of range clamps to the range.
    hal::CanFrame f = frame_for(kIdTelemetry);
    set(f, kTelemetrySignals[0], 10.0);
    EXPECT_NEAR(get(f, kTelemetrySignals[0]), 3.2767, 1e-9);
    set(f, kTelemetrySignals[0], -10.0);
    EXPECT_NEAR(get(f, kTelemetrySignals[0]), -3.2768, 1e-9);
}

TEST(CanProtocol, TypedMessagesRoundTrip) {
    Command c;
    c.arm = ArmRequest::kArm;
    c.mode = ModeRequest::kAutoFull;
    c.route = RoutePrior::kRight;
    c.speed_limit_mps = 1.24;
    c.feedback = Feedback::kBad;
    c.counter = 13;
    const Command back = unpack_command(pack(c));
    EXPECT_EQ(back.arm, c.arm);
    EXPECT_EQ(back.mode, c.mode);
    EXPECT_EQ(back.route, c.route);
    EXPECT_NEAR(back.speed_limit_mps, 1.24, 0.01);
    EXPECT_EQ(back.feedback, c.feedback);
    EXPECT_EQ(back.counter, 13);
    Telemetry t;
    t.steer_rad = -0.3141;
    t.throttle = 0.5;
    t.evidence = 12.34;
    t.coherence = 0.9;
    t.mode = 3;
    t.needs_supervision = true;
    t.armed = true;
    t.counter = 200;
    const Telemetry tb = unpack_telemetry(pack(t));
    EXPECT_NEAR(tb.steer_rad, t.steer_rad, 1e-4);
    EXPECT_NEAR(tb.evidence, 12.34, 0.005);
    EXPECT_TRUE(tb.needs_supervision);
    EXPECT_TRUE(tb.armed);
    EXPECT_FALSE(tb.failsafe);
    EXPECT_EQ(tb.counter, 200);
}

TEST(CanReceiver, UnknownIdsWrongLengthsAndSkippedCountersAreCountedAndDropped) {
    Receiver rx;
    Command cmd;
    Command c;
    c.arm = ArmRequest::kArm;
    for (std::uint8_t k = 0; k < 20; ++k) {
        c.counter = k & 15;
        // The first two only show that the sender counts.
        EXPECT_EQ(rx.accept(pack(c), cmd),
                  k < 2 ? Receiver::Kind::kDropped : Receiver::Kind::kCommand);
    }
    EXPECT_EQ(cmd.arm, ArmRequest::kArm);
    c.counter = 9;  // should have been 4
    EXPECT_EQ(rx.accept(pack(c), cmd), Receiver::Kind::kDropped);
    c.counter = 10;
    EXPECT_EQ(rx.accept(pack(c), cmd), Receiver::Kind::kDropped);
    c.counter = 11;  // in sequence twice again after the skip
    EXPECT_EQ(rx.accept(pack(c), cmd), Receiver::Kind::kCommand);

    hal::CanFrame unknown = frame_for(kIdCommand);
    unknown.id = 0x123;
    EXPECT_EQ(rx.accept(unknown, cmd), Receiver::Kind::kDropped);
    EXPECT_EQ(rx.accept(pack(Telemetry{}), cmd), Receiver::Kind::kDropped);  // ours, outbound
    hal::CanFrame short_cmd = pack(c);
    short_cmd.dlc = 2;
    EXPECT_EQ(rx.accept(short_cmd, cmd), Receiver::Kind::kDropped);
    hal::CanFrame bad_mode = pack(c);
    set(bad_mode, kCommandSignals[1], 4);
    bad_mode.data[0] =
        static_cast<std::uint8_t>(bad_mode.data[0] | (7u << 2));  // mode 7: undefined
    EXPECT_EQ(rx.accept(bad_mode, cmd), Receiver::Kind::kDropped);
    hal::CanFrame hb = frame_for(kIdHeartbeat);
    for (std::uint8_t k = 0; k < 3; ++k) {
        hb.data[0] = k;  // a heartbeat (like the bridge) needs one increment
        EXPECT_EQ(rx.accept(hb, cmd),
                  k < 1 ? Receiver::Kind::kDropped : Receiver::Kind::kHeartbeat);
    }
    RcBridge bridge;
    for (std::uint8_t k = 0; k < 3; ++k) {
        bridge.counter = k;
        const auto rc = pack(bridge);
        EXPECT_EQ(rx.accept(rc[0], cmd), Receiver::Kind::kRcBridgeA);
        EXPECT_EQ(rx.accept(rc[1], cmd),
                  k < 1 ? Receiver::Kind::kDropped : Receiver::Kind::kRcBridgeB);
    }

    const RxCounters& n = rx.counters();
    EXPECT_EQ(n.accepted, 18u + 1u + 2u + 3u + 2u);
    EXPECT_EQ(n.bad_counter, 2u + 2u + 1u + 1u);  // command start and skip, heartbeat, bridge
    EXPECT_EQ(n.unknown_id, 1u);
    EXPECT_EQ(n.own_id, 1u);
    EXPECT_EQ(n.bad_length, 1u);
    EXPECT_EQ(n.bad_value, 1u);
    EXPECT_EQ(n.dropped(), 10u);
}

TEST(CanReceiver, TheFirstCommandAfterBootAndTheOneAfterABreakAreNotTrusted) {
    Receiver rx;
    Command cmd;
    Command c;
    c.arm = ArmRequest::kArm;
    c.counter = 7;  // any counter: it proves nothing yet
    EXPECT_EQ(rx.accept(pack(c), cmd), Receiver::Kind::kDropped);
    c.counter = 8;
    EXPECT_EQ(rx.accept(pack(c), cmd), Receiver::Kind::kDropped);
    c.counter = 9;
    EXPECT_EQ(rx.accept(pack(c), cmd), Receiver::Kind::kCommand);
    c.counter = 3;  // a stray frame
    EXPECT_EQ(rx.accept(pack(c), cmd), Receiver::Kind::kDropped);
    c.counter = 4;  // not adopted as the new sequence at once
    EXPECT_EQ(rx.accept(pack(c), cmd), Receiver::Kind::kDropped);
    c.counter = 5;
    EXPECT_EQ(rx.accept(pack(c), cmd), Receiver::Kind::kCommand);
}

TEST(CanReceiver, AHeartbeatThatRepeatsItsCounterIsNoHeartbeat) {
    Receiver rx;
    Command cmd;
    hal::CanFrame hb = frame_for(kIdHeartbeat);
    for (std::uint8_t k = 0; k < 3; ++k) {
        hb.data[0] = k;
        (void)rx.accept(hb, cmd);
    }
    for (int i = 0; i < 10; ++i) EXPECT_EQ(rx.accept(hb, cmd), Receiver::Kind::kDropped) << i;
    hb.data[0] = 4;  // after a skip: the first one proves nothing, the next counts
    EXPECT_EQ(rx.accept(hb, cmd), Receiver::Kind::kDropped);
    hb.data[0] = 5;
    EXPECT_EQ(rx.accept(hb, cmd), Receiver::Kind::kHeartbeat);
    RcBridge bridge;
    for (std::uint8_t k = 0; k < 3; ++k) {
        bridge.counter = k;
        (void)rx.accept(pack(bridge)[1], cmd);
    }
    EXPECT_EQ(rx.accept(pack(bridge)[1], cmd), Receiver::Kind::kDropped);
}

TEST(CanReceiver, ADisarmIsHonouredWhateverItsCounter) {
    Receiver rx;
    Command cmd;
    Command disarm{ArmRequest::kDisarm};
    disarm.counter = 5;  // the first frame after boot
    EXPECT_EQ(rx.accept(pack(disarm), cmd), Receiver::Kind::kDisarm);
    disarm.counter = 5;  // repeated
    EXPECT_EQ(rx.accept(pack(disarm), cmd), Receiver::Kind::kDisarm);
    Command by_mode;
    by_mode.mode = ModeRequest::kDisarmed;
    by_mode.counter = 12;
    EXPECT_EQ(rx.accept(pack(by_mode), cmd), Receiver::Kind::kDisarm);
    Command arm{ArmRequest::kArm};
    arm.counter = 2;
    EXPECT_EQ(rx.accept(pack(arm), cmd), Receiver::Kind::kDropped);
    hal::CanFrame odd = pack(disarm);
    odd.data[2] = 3;  // FEEDBACK 3: undefined, but the frame still carries the disarm
    EXPECT_EQ(rx.accept(odd, cmd), Receiver::Kind::kDisarm);
    hal::CanFrame short_disarm = pack(disarm);
    short_disarm.dlc = 2;  // not this protocol's command
    EXPECT_EQ(rx.accept(short_disarm, cmd), Receiver::Kind::kDropped);
}

TEST(CanLog, CandumpLineFormat) {
    hal::CanFrame f;
    f.id = 0x200;
    f.dlc = 3;
    f.data = {0x01, 0xAB, 0xFF};
    f.stamp_ns = 1'700'000'000'123'456'789LL;
    char line[96];
    ASSERT_GT(format_candump(f, "can0", line, sizeof line), 0u);
    EXPECT_STREQ(line, "(1700000000.123456) can0 200#01ABFF\n");
    f.extended = true;
    f.id = 0x1ABCDE;
    ASSERT_GT(format_candump(f, "vcan1", line, sizeof line), 0u);
    EXPECT_STREQ(line, "(1700000000.123456) vcan1 001ABCDE#01ABFF\n");
    char tiny[8];
    EXPECT_EQ(format_candump(f, "can0", tiny, sizeof tiny), 0u);
}

}  // namespace
}  // namespace solar::drive::can
