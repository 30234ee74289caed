// RC inputs from recorded evdev streams (GamepadDecoder), the CAN bridge input, and the car's
// configuration file: every error names the file, the line and the key.
#include <gtest/gtest.h>

#include <initializer_list>
#include <vector>

#include "solar/linux_car/car_config.hpp"
#include "solar/linux_car/rc_gamepad.hpp"

namespace solar::linux_car::test {
namespace {

input_event ev(int type, int code, int value) {
    input_event e{};
    e.type = static_cast<std::uint16_t>(type);
    e.code = static_cast<std::uint16_t>(code);
    e.value = value;
    return e;
}
input_event syn() {
    return ev(EV_SYN, SYN_REPORT, 0);
}

// An Xbox-style pad: sticks -32768..32767, the mode on A / X / Y (BTN_SOUTH, BTN_NORTH,
// BTN_WEST in the kernel's names).
GamepadDecoder pad(GamepadMapping m = {}) {
    GamepadDecoder d(m);
    d.set_range(ABS_X, {-32768, 32767});
    d.set_range(ABS_Y, {-32768, 32767});
    return d;
}
void play(GamepadDecoder& d, std::initializer_list<input_event> events) {
    for (const input_event& e : events) d.feed(e);
}

TEST(RcGamepad, SticksBecomePulsesWithADeadBandAndTheDrivesSigns) {
    GamepadDecoder d = pad();
    auto p = d.pulses();
    EXPECT_EQ(p[0].us, 1500);
    EXPECT_EQ(p[1].us, 1500);
    EXPECT_EQ(p[2].us, 1000);  // the mode switch starts low: disarmed
    // Full right and full forward (evdev: right +, forward -); the drive: +1 is left, forward +.
    play(d, {ev(EV_ABS, ABS_X, 32767), ev(EV_ABS, ABS_Y, -32768)});
    EXPECT_EQ(d.pulses()[0].us, 1500);  // nothing before the frame ends
    d.feed(syn());
    p = d.pulses();
    EXPECT_EQ(p[0].us, 1000);
    EXPECT_EQ(p[1].us, 2000);
    // Inside the dead band (5 % of the half range) is the centre; just outside it, a little.
    play(d, {ev(EV_ABS, ABS_X, 1500), ev(EV_ABS, ABS_Y, -1500), syn()});
    EXPECT_EQ(d.pulses()[0].us, 1500);
    EXPECT_EQ(d.pulses()[1].us, 1500);
    play(d, {ev(EV_ABS, ABS_X, -16384), syn()});  // half left
    EXPECT_NEAR(d.steer(), (0.5 - 0.05) / 0.95, 1e-3);
}

TEST(RcGamepad, ButtonsSetTheModeSwitchAndReleasesDoNot) {
    GamepadDecoder d = pad();
    play(d, {ev(EV_KEY, BTN_NORTH, 1), syn()});
    EXPECT_EQ(d.pulses()[2].us, 1500);  // teach (X)
    play(d, {ev(EV_KEY, BTN_NORTH, 0), syn()});
    EXPECT_EQ(d.pulses()[2].us, 1500);  // released: the switch stays
    play(d, {ev(EV_KEY, BTN_WEST, 1), syn()});
    EXPECT_EQ(d.pulses()[2].us, 2000);                                   // auto (Y)
    play(d, {ev(EV_KEY, BTN_WEST, 2), ev(EV_KEY, BTN_EAST, 1), syn()});  // repeat; other button
    EXPECT_EQ(d.pulses()[2].us, 2000);
    play(d, {ev(EV_KEY, BTN_SOUTH, 1), syn()});
    EXPECT_EQ(d.pulses()[2].us, 1000);
}

TEST(RcGamepad, AnAxisCanBeTheModeSwitch) {
    GamepadMapping m;
    m.mode_axis = ABS_Z;  // a trigger, 0..255
    m.mode_channel = 4;
    GamepadDecoder d = pad(m);
    d.set_range(ABS_Z, {0, 255});
    d.set_axis(ABS_Z, 0);
    EXPECT_EQ(d.pulses()[4].us, 1000);
    play(d, {ev(EV_ABS, ABS_Z, 128), syn()});
    EXPECT_EQ(d.pulses()[4].us, 1500);
    play(d, {ev(EV_ABS, ABS_Z, 255), syn()});
    EXPECT_EQ(d.pulses()[4].us, 2000);
}

TEST(RcGamepad, AfterDroppedEventsTheFrameIsDiscardedUntilResynchronised) {
    GamepadDecoder d = pad();
    play(d, {ev(EV_ABS, ABS_X, 32767), syn()});
    ASSERT_EQ(d.pulses()[0].us, 1000);
    // The kernel's buffer overran: what follows up to the next report is incomplete.
    play(d,
         {ev(EV_SYN, SYN_DROPPED, 0), ev(EV_ABS, ABS_X, -32768), ev(EV_KEY, BTN_NORTH, 1), syn()});
    EXPECT_TRUE(d.needs_resync());
    EXPECT_EQ(d.pulses()[0].us, 1000);  // not the partial frame
    EXPECT_EQ(d.pulses()[2].us, 1000);
    d.set_axis(ABS_X, 0);  // what EVIOCGABS says now
    d.resynced();
    EXPECT_FALSE(d.needs_resync());
    EXPECT_EQ(d.pulses()[0].us, 1500);
}

TEST(RcGamepad, AMissingDeviceIsNoSignal) {
    RcGamepad g("/nonexistent/event9", {});
    EXPECT_EQ(g.open(), hal::Status::kIoError);
    EXPECT_FALSE(g.latest().valid);
}

TEST(RcCanBridge, ReturnsWhatTheBridgeSentAndNothingBefore) {
    RcCanBridge b(2);
    EXPECT_FALSE(b.latest().valid);
    hal::RcSample s;
    s.valid = true;
    s.pulse[0].us = 1234;
    s.stamp_ns = 42;
    b.feed(s);
    EXPECT_TRUE(b.latest().valid);
    EXPECT_EQ(b.latest().pulse[0].us, 1234);
    EXPECT_EQ(b.latest().stamp_ns, 42);
}

TEST(CarConfig, AGoodFileOverridesTheDefaults) {
    CarConfig c = kDefaultCar;
    const std::string e = parse_car_config(R"(# a car with a PCA9685 and a gamepad
[camera]
device = "/dev/video2"
width = 160
height = 120
format = "grey"

[servo]
kind = "pca9685"
i2c_bus = 1
i2c_address = 0x40
rate_hz = 60
steer = { channel = 2, min_us = 1100, centre_us = 1450, max_us = 1800, reverse = true }

[rc]
kind = "gamepad"
mode_buttons = [304, 305, 307]
dead_band = 0.1

[can]
interface = "vcan0"

[follow]
tracker = true
start_box_px = [60, 20, 16, 38]
lost_distance = 0.25
)",
                                           "car.toml", c);
    ASSERT_EQ(e, "");
    EXPECT_EQ(c.camera_device.view(), "/dev/video2");
    EXPECT_EQ(c.camera_width, 160);
    EXPECT_EQ(c.camera_format, hal::PixelFormat::kLuma8);
    EXPECT_EQ(c.servo_kind, ServoKind::kPca9685);
    EXPECT_EQ(c.servo_rate_hz, 60);
    EXPECT_EQ(c.servo[0].pca_channel, 2);
    EXPECT_EQ(c.servo[0].cal.centre.us, 1450);
    EXPECT_TRUE(c.servo[0].cal.reverse);
    EXPECT_EQ(c.servo[1].cal.centre.us, 1500);  // not mentioned: the default
    EXPECT_EQ(c.gamepad.mode_buttons[1], 305);
    EXPECT_DOUBLE_EQ(c.gamepad.dead_band, 0.1);
    EXPECT_EQ(c.can_interface.view(), "vcan0");
    EXPECT_TRUE(c.follow_tracker);
    EXPECT_EQ(c.follow_start_box_px[1], 20.f);
    EXPECT_EQ(c.follow_start_box_px[3], 38.f);
    EXPECT_DOUBLE_EQ(c.follow_lost_distance, 0.25);
}

TEST(CarConfig, EveryErrorNamesFileLineAndKeyAndChangesNothing) {
    const struct {
        const char* text;
        const char* message;
    } cases[] = {
        {"[camera]\nwidht = 160\n", "car.toml:2: camera.widht: unknown key (camera has device, "},
        {"[camra]\n", "car.toml:1: camra: unknown section"},
        {"[camera]\n\nwidth = \"wide\"\n", "car.toml:3: camera.width: expected an integer"},
        {"[camera]\nfps = 1000\n", "car.toml:2: camera.fps: must be in 5..120"},
        {"[servo]\nkind = \"servo\"\n",
         "car.toml:2: servo.kind: 'servo' is none of sysfs_pwm, pca9685"},
        {"[servo]\nsteer = { min_us = 1600, centre_us = 1500, max_us = 2000 }\n",
         "car.toml:2: servo.steer: needs min_us < centre_us < max_us"},
        {"[servo]\nsteer = { chanel = 1 }\n", "car.toml:2: servo.steer.chanel: unknown key"},
        {"[rc]\nmode_buttons = [304, 305]\n", "car.toml:2: rc.mode_buttons: expected three"},
        {"[rc]\nsteer_invert = 1\n", "car.toml:2: rc.steer_invert: expected true or false"},
        {"[can]\ninterface = \"a-name-much-too-long\"\n",
         "car.toml:2: can.interface: longer than 15"},
        {"[camera]\nwidth = 160\nwidth = 320\n", "car.toml:3: "},  // TOML: a key twice
        {"[camera\n", "car.toml:1: "},
        {"[servo]\nsteer = { channel = 1 }\nthrottle = { channel = 1 }\n",
         "car.toml:3: servo.throttle: the same output as servo.steer"},
        {"[camera]\nheight = 120\nroi_top_row = 110\n",
         "car.toml:3: camera.roi_top_row: leaves fewer than 16 image rows"},
        {"[rc]\nsteer_us = [1500, 1000, 2000]\n", "car.toml:2: rc.steer_us: needs min < centre"},
        {"[can]\nheartbeat_timeout_ms = 500\n",
         "car.toml:2: can.heartbeat_timeout_ms: must be in 20..250"},
        {"[follow]\nstart_box_px = [1, 2, \"three\", 4]\n",
         "car.toml:2: follow.start_box_px: expected a number"},
        {"[follow]\nlost_distance = 3\n", "car.toml:2: follow.lost_distance: must be in 0.01..2"},
        {"[follow]\nstart_box_px = [1, 2, 3]\n",
         "car.toml:2: follow.start_box_px: expected [x, y, w, h]"},
        {"[follow]\ntracker = true\n",
         "car.toml:2: follow.start_box_px: with tracker = true, a box of at least 4 x 4"},
        {"[follow]\ntracker = true\nstart_box_px = [300, 20, 40, 40]\n",
         "car.toml:3: follow.start_box_px: with tracker = true, a box of at least 4 x 4 inside "
         "the 320 x 240"},
    };
    for (const auto& k : cases) {
        CarConfig c = kDefaultCar;
        const std::string e = parse_car_config(k.text, "car.toml", c);
        EXPECT_EQ(e.rfind(k.message, 0), 0u) << "for:\n" << k.text << "got: " << e;
        EXPECT_EQ(c.camera_width, kDefaultCar.camera_width);
        EXPECT_EQ(c.servo_kind, kDefaultCar.servo_kind);
    }
    CarConfig c = kDefaultCar;
    EXPECT_EQ(load_car_config("/nonexistent/car.toml", c), "/nonexistent/car.toml: cannot be read");
}

// Found by tests/fuzz (fuzz_car_config): text toml++ 3.3 cannot take (an assertion, or
// __builtin_unreachable) is refused before it reads it, with the line; a comment may still hold
// any UTF-8.
TEST(CarConfig, TextTheTomlLibraryCannotTakeIsRefusedWithItsLine) {
    const struct {
        std::string text;
        const char* message;
    } cases[] = {
        {std::string("[camera]\nwidth = 3") + '\0' + "\n",
         "car.toml:2: a control character (byte 0)"},
        {"[ = 640\n", "car.toml:1: a [table] header needs a name"},
        {"[camera]\n[[[1]]]\n", "car.toml:2: a [table] header needs a name"},
        {"[camera]\nwidth = 48\xc9\x96\n", "car.toml:2: a byte above 0x7F outside a comment"},
        {"[camera]\ndevice = \"/dev/vid\xc3\xa9o\"\n",
         "car.toml:2: a byte above 0x7F outside a comment"},
        {"\"\"\"\\\"\\\xce\xa5\"", "car.toml:1: a byte above 0x7F outside a comment"},
    };
    for (const auto& k : cases) {
        CarConfig c = kDefaultCar;
        const std::string e = parse_car_config(k.text, "car.toml", c);
        EXPECT_EQ(e.rfind(k.message, 0), 0u) << "got: " << e;
        EXPECT_EQ(c.camera_width, kDefaultCar.camera_width);
    }
    CarConfig c = kDefaultCar;
    EXPECT_EQ(parse_car_config("# caméra de la voiture, 320 × 240\n[camera] # é\nwidth = 640\n",
                               "car.toml", c),
              "");
    EXPECT_EQ(c.camera_width, 640);
    c = kDefaultCar;  // a byte order mark, as Windows' Notepad writes it, is no error
    EXPECT_EQ(parse_car_config("\xEF\xBB\xBF[camera]\nwidth = 480\n", "car.toml", c), "");
    EXPECT_EQ(c.camera_width, 480);
}

}  // namespace
}  // namespace solar::linux_car::test

namespace solar::linux_car::test {
namespace {
// The config the .deb installs lists every key with its default: it must load and change
// nothing but the camera's path (the udev rule's link).
TEST(CarConfig, TheShippedConfigLoadsAndHoldsTheDefaults) {
    CarConfig c = kDefaultCar;
    ASSERT_EQ(load_car_config(SOLAR_SHIPPED_CAR_TOML, c), "");
    EXPECT_EQ(c.camera_device.view(), "/dev/solar-camera");
    EXPECT_EQ(c.camera_width, kDefaultCar.camera_width);
    EXPECT_EQ(c.servo_rate_hz, kDefaultCar.servo_rate_hz);
    EXPECT_EQ(c.servo[0].cal.centre, kDefaultCar.servo[0].cal.centre);
    EXPECT_EQ(c.gamepad.mode_buttons, kDefaultCar.gamepad.mode_buttons);
    EXPECT_EQ(c.gamepad.steer_invert, kDefaultCar.gamepad.steer_invert);
    EXPECT_EQ(c.can_interface.view(), kDefaultCar.can_interface.view());
    EXPECT_EQ(c.watchdog_timeout_s, kDefaultCar.watchdog_timeout_s);
    EXPECT_EQ(c.follow_tracker, kDefaultCar.follow_tracker);
    EXPECT_DOUBLE_EQ(c.follow_lost_distance, kDefaultCar.follow_lost_distance);
}
}  // namespace
}  // namespace solar::linux_car::test
