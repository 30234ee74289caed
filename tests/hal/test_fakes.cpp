// The HAL fakes satisfy the concepts and behave as documented (they stand in for devices).
#include <gtest/gtest.h>

#include <solar/hal/fakes/can_loopback.hpp>
#include <solar/hal/fakes/fake_camera.hpp>
#include <solar/hal/fakes/fake_clock.hpp>
#include <solar/hal/fakes/fake_rc.hpp>
#include <solar/hal/fakes/fake_servo.hpp>
#include <solar/hal/fakes/fake_watchdog.hpp>
#include <solar/hal/fakes/memory_storage.hpp>
#include <solar/hal/hal.hpp>
#include <vector>

namespace solar::hal {
namespace {

struct FakeBoard {
    using Camera = FakeCamera<8, 4>;
    using Servo = FakeServo;
    using Rc = FakeRc;
    using Can = CanLoopback<>;
    using Clock = FakeClock;
    using Storage = MemoryStorage<>;
    using Watchdog = FakeWatchdog<FakeClock>;
};
static_assert(Board<FakeBoard>);

CanFrame frame(std::uint32_t id, std::uint8_t dlc = 2) {
    CanFrame f;
    f.id = id;
    f.dlc = dlc;
    f.data[0] = static_cast<std::uint8_t>(id);
    return f;
}

TEST(CanLoopback, DeliversThroughFiltersAndCountsWhatItDrops) {
    CanLoopback<4> bus(true);  // a node that hears its own frames
    const std::array<CanFilter, 1> only_0x100{CanFilter{0x100, 0x7F0}};
    ASSERT_EQ(bus.set_filters(only_0x100), Status::kOk);
    EXPECT_EQ(bus.send(frame(0x101)), Status::kOk);
    EXPECT_EQ(bus.send(frame(0x200)), Status::kOk);  // on the bus, but filtered here
    CanFrame in;
    ASSERT_EQ(bus.receive(in, 0), Status::kOk);
    EXPECT_EQ(in.id, 0x101u);
    EXPECT_EQ(bus.receive(in, 0), Status::kTimeout);
    auto c = bus.counters();
    EXPECT_EQ(c.tx_frames, 2u);
    EXPECT_EQ(c.rx_frames, 1u);
    EXPECT_EQ(c.rx_filtered, 1u);

    for (int i = 0; i < 6; ++i) bus.inject(frame(0x105));
    c = bus.counters();
    EXPECT_EQ(bus.pending(), 4u);
    EXPECT_EQ(c.rx_overrun, 2u);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(bus.receive(in, 0), Status::kOk);
    EXPECT_EQ(bus.receive(in, 0), Status::kTimeout);
}

TEST(CanLoopback, RefusesBadFramesIdsOffTheWhitelistAndSendingWhenBusOff) {
    CanLoopback<> bus;
    EXPECT_EQ(bus.send(frame(0x800)), Status::kInvalidArgument);  // not an 11-bit id
    EXPECT_EQ(bus.send(frame(0x10, 9)), Status::kInvalidArgument);
    const std::array<std::uint32_t, 2> allowed{0x300, 0x301};
    ASSERT_EQ(bus.set_tx_whitelist(allowed), Status::kOk);
    EXPECT_EQ(bus.send(frame(0x302)), Status::kRejected);
    EXPECT_EQ(bus.send(frame(0x301)), Status::kOk);
    bus.set_state(BusState::kBusOff);
    EXPECT_EQ(bus.send(frame(0x300)), Status::kBusOff);
    EXPECT_EQ(bus.state(), BusState::kBusOff);
    const auto c = bus.counters();
    EXPECT_EQ(c.tx_errors, 4u);
    EXPECT_EQ(c.tx_frames, 1u);
    EXPECT_EQ(c.bus_errors, 1u);
    const std::vector<CanFilter> too_many(9);
    EXPECT_EQ(bus.set_filters(too_many), Status::kInvalidArgument);
}

TEST(MemoryStorage, ReplacesWholeBlobsAndReportsSizes) {
    MemoryStorage<2, 16> s;
    const std::array<std::byte, 3> a{std::byte{1}, std::byte{2}, std::byte{3}};
    const std::array<std::byte, 1> b{std::byte{9}};
    ASSERT_EQ(s.write("m", a), Status::kOk);
    ASSERT_EQ(s.write("m", b), Status::kOk);
    std::array<std::byte, 16> out{};
    std::size_t size = 0;
    ASSERT_EQ(s.read("m", out, size), Status::kOk);
    EXPECT_EQ(size, 1u);
    EXPECT_EQ(out[0], std::byte{9});
    std::array<std::byte, 0> tiny{};
    ASSERT_EQ(s.write("n", a), Status::kOk);
    EXPECT_EQ(s.read("n", tiny, size), Status::kOverflow);
    EXPECT_EQ(size, 3u);
    std::array<std::byte, 2> head{};
    EXPECT_EQ(s.read("n", head, size), Status::kOverflow);
    EXPECT_EQ(head[0], std::byte{1});  // the blob's first bytes
    EXPECT_EQ(head[1], std::byte{2});
    EXPECT_EQ(s.write("x", a), Status::kOverflow);  // both slots used
    EXPECT_EQ(s.rename("n", "m"), Status::kOk);     // replaces m
    ASSERT_EQ(s.read("m", out, size), Status::kOk);
    EXPECT_EQ(size, 3u);
    EXPECT_EQ(s.remove("n"), Status::kNotFound);
    EXPECT_EQ(s.write("../x", a), Status::kInvalidArgument);
}

TEST(FakeCamera, HandsOutEachFrameOnceWithSequenceAndStamp) {
    FakeCamera<4, 2> cam;
    EXPECT_FALSE(cam.try_latest().has_value());
    cam.pixels()[5] = 77;
    cam.publish(1000);
    const auto f = cam.try_latest();
    ASSERT_TRUE(f.has_value());
    EXPECT_EQ(f->width, 4);
    EXPECT_EQ(f->stride_bytes, 4);
    EXPECT_EQ(f->row(1)[1], 77);
    EXPECT_EQ(f->stamp_ns, 1000);
    EXPECT_EQ(f->sequence, 1u);
    EXPECT_FALSE(cam.try_latest().has_value());
    cam.drop(3);
    cam.publish(2000);
    EXPECT_EQ(cam.wait_latest(0)->sequence, 5u);
}

TEST(FakeServo, ClampsToCalibration) {
    FakeServo servo(
        {PulseCalibration{PulseUs{1200}, PulseUs{1500}, PulseUs{1800}, false}, PulseCalibration{}});
    EXPECT_EQ(servo.write(Channel::kSteering, PulseUs{2500}), Status::kOk);
    EXPECT_EQ(servo.last(Channel::kSteering), PulseUs{1800});
    EXPECT_EQ(servo.write(static_cast<Channel>(7), PulseUs{1500}), Status::kInvalidArgument);
    EXPECT_EQ(servo.update_rate_hz(), 50);
}

TEST(FakeClockAndWatchdog, SleepAdvancesTimeAndTheWatchdogSeesMissedKicks) {
    FakeClock clock(100);
    FakeWatchdog<FakeClock> dog(clock, 50);
    clock.sleep_until(140);
    EXPECT_EQ(clock.now_ns(), 140);
    clock.sleep_until(120);  // never backwards
    EXPECT_EQ(clock.now_ns(), 140);
    EXPECT_FALSE(dog.expired());
    clock.advance(20);
    EXPECT_TRUE(dog.expired());
    dog.kick();
    EXPECT_FALSE(dog.expired());
    EXPECT_EQ(dog.kicks(), 1);
}

TEST(FakeRc, ReportsLostSignal) {
    FakeRc rc(2);
    rc.set_pulse(0, PulseUs{1700}, 5);
    EXPECT_TRUE(rc.latest().valid);
    EXPECT_EQ(rc.latest().pulse[0], PulseUs{1700});
    rc.lose_signal();
    EXPECT_FALSE(rc.latest().valid);
    EXPECT_EQ(rc.mode_channel(), 2u);
}

}  // namespace
}  // namespace solar::hal
