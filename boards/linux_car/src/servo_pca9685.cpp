// I2cDev (the Linux i2c-dev interface: I2C_SLAVE, then read()/write()) and the PCA9685's
// oscillator wait.
#include "solar/linux_car/servo_pca9685.hpp"

#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

#include <cstdio>

namespace solar::linux_car {

I2cDev::~I2cDev() {
    if (fd_ >= 0) ::close(fd_);
}

hal::Status I2cDev::open(int bus, int address) noexcept {
    std::array<char, 32> path{};
    std::snprintf(path.data(), path.size(), "/dev/i2c-%d", bus);
    fd_ = ::open(path.data(), O_RDWR | O_CLOEXEC);
    if (fd_ < 0) return hal::Status::kIoError;
    if (::ioctl(fd_, I2C_SLAVE, address) < 0) {
        ::close(fd_);
        fd_ = -1;
        return hal::Status::kIoError;
    }
    return hal::Status::kOk;
}

hal::Status I2cDev::write(std::span<const std::uint8_t> bytes) noexcept {
    if (fd_ < 0) return hal::Status::kIoError;
    return ::write(fd_, bytes.data(), bytes.size()) == static_cast<ssize_t>(bytes.size())
               ? hal::Status::kOk
               : hal::Status::kIoError;
}

hal::Status I2cDev::read(std::uint8_t reg, std::span<std::uint8_t> out) noexcept {
    if (fd_ < 0) return hal::Status::kIoError;
    if (::write(fd_, &reg, 1) != 1) return hal::Status::kIoError;
    return ::read(fd_, out.data(), out.size()) == static_cast<ssize_t>(out.size())
               ? hal::Status::kOk
               : hal::Status::kIoError;
}

void sleep_for_pca9685_oscillator() noexcept {
    const timespec t{0, 500'000};
    ::nanosleep(&t, nullptr);
}

}  // namespace solar::linux_car
