// ServoSysfsPwm: the kernel PWM class through sysfs, as documented in
// Documentation/driver-api/pwm.rst (export, period, duty_cycle, polarity, enable, in ns).
#include "solar/linux_car/servo_sysfs_pwm.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "solar/posix/sysfs.hpp"

namespace solar::linux_car {

ServoSysfsPwm::ServoSysfsPwm(std::string_view root,
                             const std::array<PwmOutput, hal::kServoChannels>& outputs,
                             const std::array<hal::PulseCalibration, hal::kServoChannels>& cal,
                             int rate_hz) noexcept
    : out_(outputs), cal_(cal), rate_hz_(rate_hz) {
    std::snprintf(root_.data(), root_.size(), "%.*s", static_cast<int>(root.size()), root.data());
    for (std::size_t i = 0; i < last_.size(); ++i) last_[i] = cal_[i].centre;
}

ServoSysfsPwm::~ServoSysfsPwm() {
    for (std::size_t i = 0; i < duty_fd_.size(); ++i) {
        if (duty_fd_[i] < 0) continue;
        (void)write(static_cast<hal::Channel>(i), cal_[i].centre);
        ::close(duty_fd_[i]);
        duty_fd_[i] = -1;
    }
}

void ServoSysfsPwm::fail(const char* what, const Path& path) noexcept {
    std::snprintf(error_.data(), error_.size(), "%s %s: %s", what, path.data(),
                  std::strerror(errno));
}

hal::Status ServoSysfsPwm::setup(std::size_t i) noexcept {
    const PwmOutput& o = out_[i];
    Dir dir{};
    Path file{};
    std::snprintf(dir.data(), dir.size(), "%s/pwmchip%d/pwm%d", root_.data(), o.chip, o.channel);
    struct stat st {};
    if (::stat(dir.data(), &st) != 0) {
        std::snprintf(file.data(), file.size(), "%s/pwmchip%d/export", root_.data(), o.chip);
        if (!posix::write_text(file.data(), static_cast<long long>(o.channel))) {
            fail("cannot export through", file);
            return hal::Status::kIoError;
        }
        // udev may still be creating (and chowning) the directory: wait up to 1 s for it.
        for (int n = 0; n < 100 && ::stat(dir.data(), &st) != 0; ++n) {
            const timespec ten_ms{0, 10'000'000};
            ::nanosleep(&ten_ms, nullptr);
        }
    }
    const auto attr = [&](const char* name) -> const char* {
        std::snprintf(file.data(), file.size(), "%s/%s", dir.data(), name);
        return file.data();
    };
    const auto put = [&](const char* name, long long value) {
        if (posix::write_text(attr(name), value)) return true;
        fail("cannot write", file);
        return false;
    };
    const long long period_ns = 1'000'000'000LL / rate_hz_;
    const long long neutral_ns = 1000LL * cal_[i].clamp(cal_[i].centre).us;
    // Disabled while it changes; the duty never exceeds the period at any moment (the kernel
    // refuses it), and the polarity may only change while disabled (not every chip has one).
    (void)posix::write_text(attr("enable"), 0LL);
    if (!put("duty_cycle", 0) || !put("period", period_ns)) return hal::Status::kIoError;
    (void)posix::write_text(attr("polarity"), "normal");
    if (!put("duty_cycle", neutral_ns) || !put("enable", 1)) return hal::Status::kIoError;
    const int fd = ::open(attr("duty_cycle"), O_WRONLY | O_CLOEXEC);
    if (fd < 0) {
        fail("cannot open", file);
        return hal::Status::kIoError;
    }
    duty_fd_[i] = fd;
    last_[i] = cal_[i].centre;
    return hal::Status::kOk;
}

hal::Status ServoSysfsPwm::open() noexcept {
    error_[0] = '\0';
    if (rate_hz_ < 40 || rate_hz_ > 400) {
        std::snprintf(error_.data(), error_.size(), "PWM rate %d Hz outside 40..400", rate_hz_);
        return hal::Status::kInvalidArgument;
    }
    for (std::size_t i = 0; i < out_.size(); ++i)
        if (const hal::Status st = setup(i); st != hal::Status::kOk) return st;
    return hal::Status::kOk;
}

hal::Status ServoSysfsPwm::write(hal::Channel c, hal::PulseUs p) noexcept {
    const std::size_t i = hal::index(c);
    if (i >= duty_fd_.size()) return hal::Status::kInvalidArgument;
    if (duty_fd_[i] < 0) return hal::Status::kIoError;
    const hal::PulseUs clamped = cal_[i].clamp(p);
    std::array<char, 24> text{};
    const int n = std::snprintf(text.data(), text.size(), "%lld\n", 1000LL * clamped.us);
    if (::pwrite(duty_fd_[i], text.data(), static_cast<std::size_t>(n), 0) != n)
        return hal::Status::kIoError;
    last_[i] = clamped;
    return hal::Status::kOk;
}

}  // namespace solar::linux_car
