// StorageFile: POSIX files, replaced by write-temporary + fsync + rename, so a reader (or a
// power cut) sees the old blob or the new one, never half of one; a writer thread for the loop.
#include "solar/posix/storage_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

namespace solar::posix {

const FileOps kSystemFileOps{
    [](const char* path, int flags, mode_t mode) noexcept { return ::open(path, flags, mode); },
    [](int fd, const void* data, std::size_t n) noexcept { return ::write(fd, data, n); },
    [](int fd, void* data, std::size_t n) noexcept { return ::read(fd, data, n); },
    [](int fd) noexcept { return ::fsync(fd); },
    [](int fd) noexcept { return ::close(fd); },
    [](const char* from, const char* to) noexcept { return ::rename(from, to); },
    [](const char* path) noexcept { return ::unlink(path); },
};

StorageFile::StorageFile(std::string_view folder, Completion completion) noexcept {
    const std::size_t n = std::min(folder.size(), folder_.size() - 1);
    std::memcpy(folder_.data(), folder.data(), n);
    folder_[n] = '\0';
    if (completion == Completion::kBackground) {
        try {
            worker_ = std::thread([this] { run(); });
        } catch (...) {
            // No thread (resource limits): writes complete inline, correct but not in the
            // background; background_active() reports it.
        }
    }
}

StorageFile::~StorageFile() {
    if (!worker_.joinable()) return;
    {
        const std::lock_guard<std::mutex> lock(m_);
        stop_ = true;
    }
    cv_.notify_all();
    worker_.join();
}

void StorageFile::run() noexcept {
    std::unique_lock<std::mutex> lock(m_);
    while (true) {
        cv_.wait(lock, [this] { return pending_ || stop_; });
        if (pending_) {
            // The name and the blob stay as they are while busy_: begin_write refuses until then.
            const std::string_view name(pending_name_.data());
            const std::span<const std::byte> blob = pending_blob_;
            pending_ = false;
            lock.unlock();
            const hal::Status st = replace(name, blob);
            lock.lock();
            last_write_ = st;
            busy_ = false;
            cv_.notify_all();  // a write() waiting for its turn
            continue;
        }
        if (stop_) return;
    }
}

hal::Status StorageFile::begin_write(std::string_view name,
                                     std::span<const std::byte> blob) noexcept {
    if (!hal::valid_storage_name(name)) return hal::Status::kInvalidArgument;
    if (!worker_.joinable()) {
        last_write_ = replace(name, blob);
        return hal::Status::kOk;
    }
    {
        const std::lock_guard<std::mutex> lock(m_);
        if (busy_) return hal::Status::kNotReady;
        std::memcpy(pending_name_.data(), name.data(), name.size());  // <= 63 characters
        pending_name_[name.size()] = '\0';
        pending_blob_ = blob;
        pending_ = busy_ = true;
    }
    cv_.notify_all();  // the writer thread (a write() waiting for its turn re-checks and waits on)
    return hal::Status::kOk;
}

hal::Status StorageFile::poll_write() noexcept {
    if (!worker_.joinable()) return last_write_;
    const std::lock_guard<std::mutex> lock(m_);
    return busy_ ? hal::Status::kNotReady : last_write_;
}

bool StorageFile::path(std::string_view name, const char* suffix, Path& buf) const noexcept {
    if (!hal::valid_storage_name(name)) return false;
    const int n = std::snprintf(buf.data(), buf.size(), "%s/%.*s%s", folder_.data(),
                                static_cast<int>(name.size()), name.data(), suffix);
    return n > 0 && static_cast<std::size_t>(n) < buf.size();
}

hal::Status StorageFile::write(std::string_view name, std::span<const std::byte> blob) noexcept {
    if (!worker_.joinable()) return replace(name, blob);
    // One write at a time: a background write in flight finishes first (they would share the
    // temporary), and none starts meanwhile.
    {
        std::unique_lock<std::mutex> lock(m_);
        cv_.wait(lock, [this] { return !busy_; });
        busy_ = true;
    }
    const hal::Status st = replace(name, blob);
    {
        const std::lock_guard<std::mutex> lock(m_);
        busy_ = false;
    }
    cv_.notify_all();
    return st;
}

hal::Status StorageFile::replace(std::string_view name, std::span<const std::byte> blob) noexcept {
    Path tmp{}, final_path{};
    if (!path(name, ".tmp", tmp) || !path(name, "", final_path))
        return hal::Status::kInvalidArgument;
    // A temporary left by a write that died (maybe read-only, or longer) is replaced, not reused.
    ops_->unlink(tmp.data());
    const int fd = ops_->open(tmp.data(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) return hal::Status::kIoError;
    std::size_t done = 0;
    while (done < blob.size()) {
        const ssize_t w = ops_->write(fd, blob.data() + done, blob.size() - done);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) {
            ops_->close(fd);
            ops_->unlink(tmp.data());
            return hal::Status::kIoError;
        }
        done += static_cast<std::size_t>(w);
    }
    const bool synced = ops_->fsync(fd) == 0;
    if (ops_->close(fd) != 0 || !synced || ops_->rename(tmp.data(), final_path.data()) != 0) {
        ops_->unlink(tmp.data());
        return hal::Status::kIoError;
    }
    // Make the rename itself durable.
    const int dir = ops_->open(folder_.data(), O_RDONLY | O_DIRECTORY | O_CLOEXEC, 0);
    if (dir >= 0) {
        ops_->fsync(dir);
        ops_->close(dir);
    }
    return hal::Status::kOk;
}

hal::Status StorageFile::read(std::string_view name, std::span<std::byte> out,
                              std::size_t& size) noexcept {
    Path p{};
    if (!path(name, "", p)) return hal::Status::kInvalidArgument;
    const int fd = ops_->open(p.data(), O_RDONLY | O_CLOEXEC, 0);
    if (fd < 0) return errno == ENOENT ? hal::Status::kNotFound : hal::Status::kIoError;
    struct stat st {};
    if (::fstat(fd, &st) != 0) {
        ops_->close(fd);
        return hal::Status::kIoError;
    }
    size = static_cast<std::size_t>(st.st_size);
    const std::size_t want = size < out.size() ? size : out.size();  // a larger blob: its head
    std::size_t done = 0;
    while (done < want) {
        const ssize_t r = ops_->read(fd, out.data() + done, want - done);
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) break;
        done += static_cast<std::size_t>(r);
    }
    ops_->close(fd);
    if (done != want) return hal::Status::kIoError;
    return size > out.size() ? hal::Status::kOverflow : hal::Status::kOk;
}

hal::Status StorageFile::remove(std::string_view name) noexcept {
    Path p{};
    if (!path(name, "", p)) return hal::Status::kInvalidArgument;
    if (ops_->unlink(p.data()) == 0) return hal::Status::kOk;
    return errno == ENOENT ? hal::Status::kNotFound : hal::Status::kIoError;
}

hal::Status StorageFile::rename(std::string_view from, std::string_view to) noexcept {
    Path a{}, b{};
    if (!path(from, "", a) || !path(to, "", b)) return hal::Status::kInvalidArgument;
    if (ops_->rename(a.data(), b.data()) == 0) return hal::Status::kOk;
    return errno == ENOENT ? hal::Status::kNotFound : hal::Status::kIoError;
}

}  // namespace solar::posix
