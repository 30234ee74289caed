// Storage as files in one folder, replaced atomically (write to a temporary, fsync, rename);
// begin_write hands the write to a writer thread so a control loop never waits for the card.
#pragma once

#include <array>
#include <condition_variable>
#include <cstddef>
#include <mutex>
#include <span>
#include <string_view>
#include <thread>

#include "solar/hal/interfaces.hpp"

#include <sys/types.h>

namespace solar::posix {

// The system calls StorageFile makes, as a table a test may replace to inject the medium's
// faults (ENOSPC, EIO, EROFS, a write cut short), as SQLite's test VFS does. kSystemFileOps is
// the kernel's.
struct FileOps {
    int (*open)(const char* path, int flags, mode_t mode) noexcept;
    ssize_t (*write)(int fd, const void* data, std::size_t n) noexcept;
    ssize_t (*read)(int fd, void* data, std::size_t n) noexcept;
    int (*fsync)(int fd) noexcept;
    int (*close)(int fd) noexcept;
    int (*rename)(const char* from, const char* to) noexcept;
    int (*unlink)(const char* path) noexcept;
};
extern const FileOps kSystemFileOps;

class StorageFile {
public:
    // kBackground: begin_write returns at once and a writer thread (started here) does the
    // write. kInline: begin_write does the write before it returns, for a simulated clock that
    // must not move while the medium works (host_sim) and for tools.
    enum class Completion : std::uint8_t { kInline, kBackground };

    // `folder` must exist; names are checked with hal::valid_storage_name. If the writer thread
    // cannot be started, writes complete inline (background_active() tells).
    explicit StorageFile(std::string_view folder,
                         Completion completion = Completion::kBackground) noexcept;
    // Finishes a write in flight, then stops the writer.
    ~StorageFile();
    StorageFile(const StorageFile&) = delete;
    StorageFile& operator=(const StorageFile&) = delete;

    // Replaces `name` and returns when the data and the rename are on the medium (after a
    // background write in flight, if any: one write at a time).
    hal::Status write(std::string_view name, std::span<const std::byte> blob) noexcept;
    // Starts the same replacement; `blob` must stay untouched until poll_write() stops
    // answering kNotReady. kNotReady while a write is in flight, kInvalidArgument for a bad name.
    hal::Status begin_write(std::string_view name, std::span<const std::byte> blob) noexcept;
    // kNotReady while the write runs, then its result (the last result once idle).
    hal::Status poll_write() noexcept;
    hal::Status read(std::string_view name, std::span<std::byte> out, std::size_t& size) noexcept;
    hal::Status remove(std::string_view name) noexcept;
    hal::Status rename(std::string_view from, std::string_view to) noexcept;

    [[nodiscard]] bool background_active() const noexcept { return worker_.joinable(); }
    // Replaces the system calls (fault injection); `ops` must outlive the storage. Call while
    // no write is in flight.
    void use_file_ops(const FileOps& ops) noexcept { ops_ = &ops; }

private:
    using Path = std::array<char, 4096>;
    // Builds folder/name[suffix] into buf; false if too long or the name is not allowed.
    bool path(std::string_view name, const char* suffix, Path& buf) const noexcept;
    void run() noexcept;
    hal::Status replace(std::string_view name, std::span<const std::byte> blob) noexcept;

    Path folder_{};
    const FileOps* ops_ = &kSystemFileOps;
    std::mutex m_;
    std::condition_variable cv_;
    std::thread worker_;
    // Guarded by m_: the write handed to the worker, and its result.
    std::array<char, 64> pending_name_{};
    std::span<const std::byte> pending_blob_;
    bool pending_ = false, busy_ = false, stop_ = false;
    hal::Status last_write_ = hal::Status::kOk;
};

}  // namespace solar::posix
