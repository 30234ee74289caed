// Small text files of sysfs and procfs: one value written or read per call, no heap.
#pragma once

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <optional>

namespace solar::posix {

// Writes `text` to `path` in one write (as sysfs wants); false with errno set on failure.
inline bool write_text(const char* path, const char* text) noexcept {
    const int fd = ::open(path, O_WRONLY | O_CLOEXEC);
    if (fd < 0) return false;
    const std::size_t n = std::strlen(text);
    const bool ok = ::write(fd, text, n) == static_cast<ssize_t>(n);
    const int e = errno;
    ::close(fd);
    errno = e;
    return ok;
}
inline bool write_text(const char* path, long long value) noexcept {
    std::array<char, 24> text{};
    std::snprintf(text.data(), text.size(), "%lld\n", value);
    return write_text(path, text.data());
}
// The integer at the start of `path`, if it holds one.
inline std::optional<long long> read_integer(const char* path) noexcept {
    const int fd = ::open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) return std::nullopt;
    std::array<char, 32> text{};
    const ssize_t n = ::read(fd, text.data(), text.size() - 1);
    ::close(fd);
    if (n <= 0) return std::nullopt;
    long long v = 0;
    if (std::sscanf(text.data(), "%lld", &v) != 1) return std::nullopt;
    return v;
}

}  // namespace solar::posix
