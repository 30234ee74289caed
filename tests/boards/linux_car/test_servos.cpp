// The servo outputs: ServoSysfsPwm against a temporary sysfs PWM tree, ServoPca9685 against a
// register model of the chip (prescale only while asleep, the restart order, counts per pulse).
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "pca9685_model.hpp"
#include "solar/linux_car/servo_pca9685.hpp"
#include "solar/linux_car/servo_sysfs_pwm.hpp"

namespace solar::linux_car::test {
namespace fs = std::filesystem;
namespace {

struct SysfsTree {
    fs::path root;
    SysfsTree() {
        root = fs::temp_directory_path() /
               ("solar_pwm_" + std::to_string(::getpid()) + "_" + std::to_string(++count()));
        fs::create_directories(root / "pwmchip0");
        put("pwmchip0/export", "");
        put("pwmchip0/npwm", "2\n");
    }
    ~SysfsTree() { fs::remove_all(root); }
    static int& count() {
        static int n = 0;
        return n;
    }
    void put(const std::string& rel, const std::string& text) const {
        std::ofstream(root / rel) << text;
    }
    // What the kernel makes when a channel is exported.
    // As the kernel does, the channel's directory appears with its attributes in it (built
    // aside, then renamed into place: a reader never sees the directory without them).
    void make_channel(int ch) const {
        const std::string d = "pwmchip0/pwm" + std::to_string(ch);
        const std::string tmp = "pwmchip0/.building-pwm" + std::to_string(ch);
        fs::create_directories(root / tmp);
        for (const char* f : {"enable", "period", "duty_cycle", "polarity"})
            put(tmp + "/" + f, "0\n");
        fs::rename(root / tmp, root / d);
    }
    [[nodiscard]] std::string get(const std::string& rel) const {
        std::ifstream f(root / rel);
        std::string s;
        std::getline(f, s);
        return s;
    }
};

const std::array<hal::PulseCalibration, 2> kCal{
    hal::PulseCalibration{{1100}, {1480}, {1900}, false},
    hal::PulseCalibration{{1000}, {1500}, {2000}, false}};

TEST(ServoSysfsPwm, ConfiguresBothChannelsNeutralAndWritesClampedDutyCycles) {
    SysfsTree t;
    t.make_channel(0);
    t.make_channel(1);
    {
        ServoSysfsPwm s(t.root.string(), {PwmOutput{0, 0}, PwmOutput{0, 1}}, kCal, 50);
        ASSERT_EQ(s.open(), hal::Status::kOk) << s.error();
        EXPECT_EQ(t.get("pwmchip0/pwm0/period"), "20000000");
        EXPECT_EQ(t.get("pwmchip0/pwm0/duty_cycle"), "1480000");  // the steering's own centre
        EXPECT_EQ(t.get("pwmchip0/pwm0/polarity"), "normal");
        EXPECT_EQ(t.get("pwmchip0/pwm0/enable"), "1");
        EXPECT_EQ(t.get("pwmchip0/pwm1/duty_cycle"), "1500000");
        ASSERT_EQ(s.write(hal::Channel::kSteering, hal::PulseUs{1700}), hal::Status::kOk);
        EXPECT_EQ(t.get("pwmchip0/pwm0/duty_cycle"), "1700000");
        ASSERT_EQ(s.write(hal::Channel::kSteering, hal::PulseUs{2500}), hal::Status::kOk);
        EXPECT_EQ(t.get("pwmchip0/pwm0/duty_cycle"), "1900000");  // clamped to its maximum
        ASSERT_EQ(s.write(hal::Channel::kThrottle, hal::PulseUs{400}), hal::Status::kOk);
        EXPECT_EQ(t.get("pwmchip0/pwm1/duty_cycle"), "1000000");
        EXPECT_EQ(s.last_written(hal::Channel::kThrottle), hal::PulseUs{1000});
    }
    // Closed: both neutral, still enabled (an ESC without a pulse may do anything).
    EXPECT_EQ(t.get("pwmchip0/pwm0/duty_cycle"), "1480000");
    EXPECT_EQ(t.get("pwmchip0/pwm1/duty_cycle"), "1500000");
    EXPECT_EQ(t.get("pwmchip0/pwm1/enable"), "1");
}

TEST(ServoSysfsPwm, ExportsAChannelThatIsNotThereAndWaitsForIt) {
    SysfsTree t;
    t.make_channel(0);
    std::atomic<bool> stop{false};
    // The kernel's side: writing N to export makes pwmN appear (a little later).
    std::thread kernel([&] {
        while (!stop) {
            if (t.get("pwmchip0/export") == "1" && !fs::exists(t.root / "pwmchip0/pwm1")) {
                std::this_thread::sleep_for(std::chrono::milliseconds(30));
                t.make_channel(1);
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(1));
        }
    });
    ServoSysfsPwm s(t.root.string(), {PwmOutput{0, 0}, PwmOutput{0, 1}}, kCal, 100);
    const hal::Status st = s.open();
    stop = true;
    kernel.join();
    ASSERT_EQ(st, hal::Status::kOk) << s.error();
    EXPECT_EQ(t.get("pwmchip0/pwm1/period"), "10000000");
    EXPECT_EQ(t.get("pwmchip0/pwm1/enable"), "1");
}

TEST(ServoSysfsPwm, AMissingChipIsRefusedNamingThePath) {
    SysfsTree t;
    ServoSysfsPwm s(t.root.string(), {PwmOutput{3, 0}, PwmOutput{3, 1}}, kCal, 50);
    EXPECT_EQ(s.open(), hal::Status::kIoError);
    EXPECT_NE(s.error().find("pwmchip3/export"), std::string_view::npos) << s.error();
    EXPECT_EQ(s.write(hal::Channel::kSteering, hal::PulseUs{1500}), hal::Status::kIoError);
    ServoSysfsPwm fast(t.root.string(), {PwmOutput{0, 0}, PwmOutput{0, 1}}, kCal, 1000);
    EXPECT_EQ(fast.open(), hal::Status::kInvalidArgument);
}

TEST(ServoPca9685, SetsThePrescaleAsleepThenRestartsAndDrivesCalibratedPulses) {
    for (const int rate : {50, 60, 100, 330}) {
        Pca9685Model chip;
        {
            ServoPca9685<Pca9685Model> s(chip, {0, 3}, kCal, rate);
            ASSERT_EQ(s.open(), hal::Status::kOk);
            EXPECT_EQ(chip.prescale_writes_ignored, 0);
            EXPECT_EQ(chip.restarts, 1);
            EXPECT_EQ(chip.restarts_before_oscillator, 0);
            EXPECT_FALSE(chip.asleep());
            // The nearest rate the prescale can make (at 330 Hz one step of it is 5 %).
            EXPECT_EQ(chip.prescale(), pca9685::prescale_for(rate));
            EXPECT_NEAR(chip.rate_hz(), rate, 0.5 * rate / chip.prescale()) << chip.prescale();
            const double count_us = 1e6 / (4096.0 * chip.rate_hz());  // one step of the chip
            EXPECT_NEAR(chip.pulse_us(0), 1480, count_us);            // neutral first
            EXPECT_NEAR(chip.pulse_us(3), 1500, count_us);
            ASSERT_EQ(s.write(hal::Channel::kSteering, hal::PulseUs{1750}), hal::Status::kOk);
            EXPECT_NEAR(chip.pulse_us(0), 1750, count_us);
            ASSERT_EQ(s.write(hal::Channel::kSteering, hal::PulseUs{2400}), hal::Status::kOk);
            EXPECT_NEAR(chip.pulse_us(0), 1900, count_us);  // clamped
            ASSERT_EQ(s.write(hal::Channel::kThrottle, hal::PulseUs{1200}), hal::Status::kOk);
            EXPECT_NEAR(chip.pulse_us(3), 1200, count_us);
            EXPECT_EQ(chip.pulse_us(1), 0);  // other outputs untouched
        }
        const double count_us = 1e6 / (4096.0 * chip.rate_hz());
        EXPECT_NEAR(chip.pulse_us(0), 1480, count_us);  // neutral on close
        EXPECT_NEAR(chip.pulse_us(3), 1500, count_us);
    }
}

// A previous run died driving full throttle; the chip kept power. Opening must not let that
// pulse resume for a moment: the outputs are neutral the instant the chip runs again.
TEST(ServoPca9685, APulseLeftByAPreviousRunNeverResumes) {
    Pca9685Model chip;
    chip.leave_pulse(3, 410);  // ~2000 us at 50 Hz on the throttle's output
    chip.leave_pulse(0, 400);
    ServoPca9685<Pca9685Model> s(chip, {0, 3}, kCal, 50);
    ASSERT_EQ(s.open(), hal::Status::kOk);
    ASSERT_EQ(chip.restarts, 1);
    const double count_us = 1e6 / (4096.0 * chip.rate_hz());
    EXPECT_NEAR(chip.pulse_at_restart_us[3], 1500, count_us);
    EXPECT_NEAR(chip.pulse_at_restart_us[0], 1480, count_us);
}

TEST(ServoPca9685, TheDatasheetPrescalesAndBadSettingsAreRefused) {
    EXPECT_EQ(pca9685::prescale_for(50), 121);  // datasheet: round(25 MHz / (4096 x 50)) - 1
    EXPECT_EQ(pca9685::prescale_for(200), 30);
    EXPECT_EQ(pca9685::prescale_for(1526), 3);
    Pca9685Model chip;
    ServoPca9685<Pca9685Model> bad_channel(chip, {0, 16}, kCal, 50);
    EXPECT_EQ(bad_channel.open(), hal::Status::kInvalidArgument);
    ServoPca9685<Pca9685Model> same_channel(chip, {2, 2}, kCal, 50);
    EXPECT_EQ(same_channel.open(), hal::Status::kInvalidArgument);
    ServoPca9685<Pca9685Model> unopened(chip, {0, 1}, kCal, 50);
    EXPECT_EQ(unopened.write(hal::Channel::kSteering, hal::PulseUs{1500}), hal::Status::kIoError);
    chip.fail_writes = true;
    ServoPca9685<Pca9685Model> broken(chip, {0, 1}, kCal, 50);
    EXPECT_EQ(broken.open(), hal::Status::kIoError);
}

}  // namespace
}  // namespace solar::linux_car::test
