// StorageFile: POSIX files, replaced by write-temporary + fsync + rename, so a reader (or a
// power cut) sees the old blob or the new one, never half of one.
#include "solar/host_sim/storage_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <cerrno>
#include <cstdio>
#include <cstring>

namespace solar::host_sim {

StorageFile::StorageFile(std::string_view folder) noexcept {
    const std::size_t n = std::min(folder.size(), folder_.size() - 1);
    std::memcpy(folder_.data(), folder.data(), n);
    folder_[n] = '\0';
}

bool StorageFile::path(std::string_view name, const char* suffix,
                       std::array<char, 4096>& buf) const noexcept {
    if (!hal::valid_storage_name(name)) return false;
    const int n = std::snprintf(buf.data(), buf.size(), "%s/%.*s%s", folder_.data(),
                                static_cast<int>(name.size()), name.data(), suffix);
    return n > 0 && static_cast<std::size_t>(n) < buf.size();
}

hal::Status StorageFile::write(std::string_view name, std::span<const std::byte> blob) noexcept {
    std::array<char, 4096> tmp{}, final_path{};
    if (!path(name, ".tmp", tmp) || !path(name, "", final_path))
        return hal::Status::kInvalidArgument;
    // A temporary left by a write that died (maybe read-only, or longer) is replaced, not reused.
    ::unlink(tmp.data());
    const int fd = ::open(tmp.data(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) return hal::Status::kIoError;
    std::size_t done = 0;
    while (done < blob.size()) {
        const ssize_t w = ::write(fd, blob.data() + done, blob.size() - done);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) {
            ::close(fd);
            ::unlink(tmp.data());
            return hal::Status::kIoError;
        }
        done += static_cast<std::size_t>(w);
    }
    const bool synced = ::fsync(fd) == 0;
    if (::close(fd) != 0 || !synced || ::rename(tmp.data(), final_path.data()) != 0) {
        ::unlink(tmp.data());
        return hal::Status::kIoError;
    }
    // Make the rename itself durable.
    const int dir = ::open(folder_.data(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dir >= 0) {
        ::fsync(dir);
        ::close(dir);
    }
    return hal::Status::kOk;
}

hal::Status StorageFile::read(std::string_view name, std::span<std::byte> out,
                              std::size_t& size) noexcept {
    std::array<char, 4096> p{};
    if (!path(name, "", p)) return hal::Status::kInvalidArgument;
    const int fd = ::open(p.data(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return errno == ENOENT ? hal::Status::kNotFound : hal::Status::kIoError;
    struct stat st {};
    if (::fstat(fd, &st) != 0) {
        ::close(fd);
        return hal::Status::kIoError;
    }
    size = static_cast<std::size_t>(st.st_size);
    if (size > out.size()) {
        ::close(fd);
        return hal::Status::kOverflow;
    }
    std::size_t done = 0;
    while (done < size) {
        const ssize_t r = ::read(fd, out.data() + done, size - done);
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) break;
        done += static_cast<std::size_t>(r);
    }
    ::close(fd);
    return done == size ? hal::Status::kOk : hal::Status::kIoError;
}

hal::Status StorageFile::remove(std::string_view name) noexcept {
    std::array<char, 4096> p{};
    if (!path(name, "", p)) return hal::Status::kInvalidArgument;
    if (::unlink(p.data()) == 0) return hal::Status::kOk;
    return errno == ENOENT ? hal::Status::kNotFound : hal::Status::kIoError;
}

hal::Status StorageFile::rename(std::string_view from, std::string_view to) noexcept {
    std::array<char, 4096> a{}, b{};
    if (!path(from, "", a) || !path(to, "", b)) return hal::Status::kInvalidArgument;
    if (::rename(a.data(), b.data()) == 0) return hal::Status::kOk;
    return errno == ENOENT ? hal::Status::kNotFound : hal::Status::kIoError;
}

}  // namespace solar::host_sim
