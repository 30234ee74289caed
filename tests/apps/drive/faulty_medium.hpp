// A storage medium that fails as a test says (ENOSPC, EIO, a read-only file system, a power
// cut after any byte): posix::StorageFile's system calls replaced, as SQLite's test VFS does.
#pragma once

#include <fcntl.h>

#include <algorithm>
#include <cerrno>
#include <cstddef>
#include <cstdint>

#include "solar/posix/storage_file.hpp"

namespace solar::drive::test {

enum class FailAt : std::uint8_t { kNone, kOpenForWriting, kWrite, kFsync, kRename };
struct Medium {
    FailAt at = FailAt::kNone;
    int error = 0;               // the errno of the failing call
    long long cut_at_byte = -1;  // a power cut after this many bytes written (-1: none)
    long long written = 0;
    bool dead = false;  // after the cut: every call fails until the next boot
};
inline Medium g_medium;  // FileOps are plain function pointers: the plan is global

inline int fail_with(int e) noexcept {
    errno = e;
    return -1;
}

inline const posix::FileOps kFaultyOps{
    [](const char* path, int flags, mode_t mode) noexcept {
        if (g_medium.dead) return fail_with(EIO);
        if (g_medium.at == FailAt::kOpenForWriting && (flags & O_WRONLY))
            return fail_with(g_medium.error);
        return posix::kSystemFileOps.open(path, flags, mode);
    },
    [](int fd, const void* data, std::size_t n) noexcept -> ssize_t {
        if (g_medium.dead) return fail_with(EIO);
        if (g_medium.at == FailAt::kWrite) return fail_with(g_medium.error);
        if (g_medium.cut_at_byte >= 0) {
            const long long left = g_medium.cut_at_byte - g_medium.written;
            if (left <= 0) {
                g_medium.dead = true;
                return fail_with(EIO);
            }
            n = std::min<std::size_t>(n, static_cast<std::size_t>(left));
        }
        const ssize_t w = posix::kSystemFileOps.write(fd, data, n);
        if (w > 0) g_medium.written += w;
        // The power goes right after the last byte that made it.
        if (g_medium.cut_at_byte >= 0 && g_medium.written >= g_medium.cut_at_byte)
            g_medium.dead = true;
        return w;
    },
    [](int fd, void* data, std::size_t n) noexcept -> ssize_t {
        if (g_medium.dead) return fail_with(EIO);
        return posix::kSystemFileOps.read(fd, data, n);
    },
    [](int fd) noexcept {
        if (g_medium.dead) return fail_with(EIO);
        if (g_medium.at == FailAt::kFsync) return fail_with(g_medium.error);
        return posix::kSystemFileOps.fsync(fd);
    },
    [](int fd) noexcept {
        const int r = posix::kSystemFileOps.close(fd);  // the descriptor goes whatever happened
        return g_medium.dead ? fail_with(EIO) : r;
    },
    [](const char* from, const char* to) noexcept {
        if (g_medium.dead) return fail_with(EIO);
        if (g_medium.at == FailAt::kRename) return fail_with(g_medium.error);
        return posix::kSystemFileOps.rename(from, to);
    },
    [](const char* path) noexcept {
        if (g_medium.dead) return fail_with(EIO);
        // A read-only file system refuses to remove files as well as to create them.
        if (g_medium.at == FailAt::kOpenForWriting && g_medium.error == EROFS)
            return fail_with(EROFS);
        return posix::kSystemFileOps.unlink(path);
    },
};

}  // namespace solar::drive::test
