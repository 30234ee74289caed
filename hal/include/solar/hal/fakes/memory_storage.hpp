// Storage in fixed memory slots, for unit tests; replaces a blob whole, like the real one.
#pragma once

#include <array>
#include <cstddef>
#include <span>
#include <string_view>

#include "solar/hal/interfaces.hpp"

namespace solar::hal {

template <std::size_t Slots = 4, std::size_t MaxBytes = 4096>
class MemoryStorage {
public:
    Status write(std::string_view name, std::span<const std::byte> blob) noexcept {
        if (!valid_storage_name(name)) return Status::kInvalidArgument;
        if (blob.size() > MaxBytes) return Status::kOverflow;
        Slot* s = find(name);
        if (!s) s = free_slot();
        if (!s) return Status::kOverflow;
        set_name(*s, name);
        for (std::size_t i = 0; i < blob.size(); ++i) s->data[i] = blob[i];
        s->size = blob.size();
        s->used = true;
        return Status::kOk;
    }
    // Memory is never slow: the write is done when it starts.
    Status begin_write(std::string_view name, std::span<const std::byte> blob) noexcept {
        last_write_ = write(name, blob);
        return Status::kOk;
    }
    Status poll_write() noexcept { return last_write_; }
    Status read(std::string_view name, std::span<std::byte> out, std::size_t& size) noexcept {
        const Slot* s = find(name);
        if (!s) return Status::kNotFound;
        size = s->size;
        const std::size_t n = s->size < out.size() ? s->size : out.size();
        for (std::size_t i = 0; i < n; ++i) out[i] = s->data[i];
        return s->size > out.size() ? Status::kOverflow : Status::kOk;
    }
    Status remove(std::string_view name) noexcept {
        Slot* s = find(name);
        if (!s) return Status::kNotFound;
        s->used = false;
        return Status::kOk;
    }
    Status rename(std::string_view from, std::string_view to) noexcept {
        if (!valid_storage_name(to)) return Status::kInvalidArgument;
        Slot* s = find(from);
        if (!s) return Status::kNotFound;
        if (Slot* existing = find(to); existing && existing != s) existing->used = false;
        set_name(*s, to);
        return Status::kOk;
    }

private:
    struct Slot {
        std::array<char, 64> name{};
        std::size_t name_len = 0;
        std::array<std::byte, MaxBytes> data{};
        std::size_t size = 0;
        bool used = false;
    };
    static void set_name(Slot& s, std::string_view name) noexcept {
        s.name_len = name.size();
        for (std::size_t i = 0; i < name.size(); ++i) s.name[i] = name[i];
    }
    Slot* find(std::string_view name) noexcept {
        for (Slot& s : slots_)
            if (s.used && std::string_view(s.name.data(), s.name_len) == name) return &s;
        return nullptr;
    }
    Slot* free_slot() noexcept {
        for (Slot& s : slots_)
            if (!s.used) return &s;
        return nullptr;
    }
    std::array<Slot, Slots> slots_{};
    Status last_write_ = Status::kOk;
};

}  // namespace solar::hal
