// Storage as files in one folder, replaced atomically (write to a temporary, fsync, rename).
#pragma once

#include <array>
#include <cstddef>
#include <span>
#include <string_view>

#include "solar/hal/interfaces.hpp"

namespace solar::host_sim {

class StorageFile {
public:
    // `folder` must exist; names are checked with hal::valid_storage_name.
    explicit StorageFile(std::string_view folder) noexcept;

    hal::Status write(std::string_view name, std::span<const std::byte> blob) noexcept;
    // A local disk under a simulated clock: the write is done (and fsync'd) when it starts,
    // and the simulated time does not move meanwhile.
    hal::Status begin_write(std::string_view name, std::span<const std::byte> blob) noexcept {
        last_write_ = write(name, blob);
        return hal::Status::kOk;
    }
    hal::Status poll_write() noexcept { return last_write_; }
    hal::Status read(std::string_view name, std::span<std::byte> out, std::size_t& size) noexcept;
    hal::Status remove(std::string_view name) noexcept;
    hal::Status rename(std::string_view from, std::string_view to) noexcept;

private:
    // Builds folder/name[suffix] into buf; false if too long or the name is not allowed.
    bool path(std::string_view name, const char* suffix,
              std::array<char, 4096>& buf) const noexcept;
    std::array<char, 4096> folder_{};
    hal::Status last_write_ = hal::Status::kOk;
};

}  // namespace solar::host_sim
