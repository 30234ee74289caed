// Drive logs: what the car saw and did, for replay and as datasets. A log is two files:
// NAME.slog (header, then records: camera frames, loop steps, CAN frames) and NAME.sidx (one
// fixed-size entry per record: time, offset, type). Little-endian; format in README.md.
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <span>
#include <string>

#include "drive/drive_loop.hpp"

namespace solar::drive::log {

inline constexpr std::array<char, 4> kLogMagic{'S', 'L', 'O', 'G'}, kIndexMagic{'S', 'I', 'D', 'X'};
inline constexpr std::uint16_t kVersion = 1;
inline constexpr std::size_t kHeaderBytes = 64, kRecordHeaderBytes = 16, kIndexEntryBytes = 24;

enum class RecordType : std::uint32_t { kFrame = 1, kStep = 2, kCan = 3, kSegment = 4 };

struct Header {
    std::int32_t width = 0, height = 0;
    std::uint8_t channels = 1;  // 1 luma, 3 RGB
    std::int32_t roi_top_row = 0;
    std::int64_t frame_period_ns = 0;
    double steer_limit_rad = 0, max_speed_mps = 0;
};

// A loop step as stored (fixed layout, 64 bytes).
struct StepEntry {
    std::int64_t stamp_ns = 0;
    std::int64_t step_ns = 0;
    std::uint64_t frame_sequence = 0;
    std::uint8_t mode = 0, cause = 0, flags = 0, route = 0;  // flags: lesson 1, predicted 2,
                                                             // needs supervision 4, frame 8
    float stick_steer = 0, stick_throttle = 0, out_steer = 0, out_throttle = 0;
    float pred_steer = 0, pred_throttle = 0, match = 0, coherence = 0;
};
static_assert(sizeof(StepEntry) == 60 || sizeof(StepEntry) == 64);

// A label for the step before it (datasets, `solar bench peers`): the frame lies in a
// multimodal segment, where each of `count` steering values (stick units, -1..1, 1 = full left)
// is a right way to go: a fork's branches, an obstacle's sides. 20 bytes.
struct SegmentEntry {
    std::uint8_t kind = 0;  // 1 a fork ahead, 2 an obstacle ahead
    std::uint8_t count = 0;
    std::uint16_t reserved = 0;
    std::array<float, 3> valid_steer{};
    float distance_m = 0;  // along the path to the fork's end or the obstacle
};
static_assert(sizeof(SegmentEntry) == 20);

[[nodiscard]] inline StepEntry entry_of(const StepRecord& r) noexcept {
    StepEntry e;
    e.stamp_ns = r.stamp_ns;
    e.step_ns = r.step_ns;
    e.frame_sequence = r.frame_sequence;
    e.mode = static_cast<std::uint8_t>(r.mode);
    e.cause = static_cast<std::uint8_t>(r.cause);
    e.flags = static_cast<std::uint8_t>((r.lesson ? 1 : 0) | (r.predicted ? 2 : 0) |
                                        (r.needs_supervision ? 4 : 0) | (r.have_frame ? 8 : 0));
    e.route = static_cast<std::uint8_t>(r.route);
    e.stick_steer = r.stick_steer, e.stick_throttle = r.stick_throttle;
    e.out_steer = r.out_steer, e.out_throttle = r.out_throttle;
    e.pred_steer = r.pred_steer, e.pred_throttle = r.pred_throttle;
    e.match = r.match, e.coherence = r.coherence;
    return e;
}

namespace detail {
template <class T>
void put(std::uint8_t* p, T v) noexcept {
    std::memcpy(p, &v, sizeof(T));
}
template <class T>
T take(const std::uint8_t* p) noexcept {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return v;
}
}  // namespace detail

// Appends records; every write goes to the log and its index entry to the index. The stdio
// buffers are given by the caller's object, so writing does not allocate after open().
class Writer {
public:
    Writer() = default;
    Writer(const Writer&) = delete;
    Writer& operator=(const Writer&) = delete;
    ~Writer() { close(); }

    bool open(const std::string& stem, const Header& h) noexcept {
        close();
        log_ = std::fopen((stem + ".slog").c_str(), "wb");
        idx_ = std::fopen((stem + ".sidx").c_str(), "wb");
        if (!log_ || !idx_) {
            close();
            return false;
        }
        std::setvbuf(log_, log_buf_.data(), _IOFBF, log_buf_.size());
        std::setvbuf(idx_, idx_buf_.data(), _IOFBF, idx_buf_.size());
        std::array<std::uint8_t, kHeaderBytes> b{};
        std::memcpy(b.data(), kLogMagic.data(), 4);
        detail::put<std::uint16_t>(b.data() + 4, kVersion);
        detail::put<std::uint16_t>(b.data() + 6, static_cast<std::uint16_t>(kHeaderBytes));
        detail::put(b.data() + 8, h.width);
        detail::put(b.data() + 12, h.height);
        detail::put(b.data() + 16, static_cast<std::int32_t>(h.channels));
        detail::put(b.data() + 20, h.roi_top_row);
        detail::put(b.data() + 24, h.frame_period_ns);
        detail::put(b.data() + 32, h.steer_limit_rad);
        detail::put(b.data() + 40, h.max_speed_mps);
        std::array<std::uint8_t, 16> ih{};
        std::memcpy(ih.data(), kIndexMagic.data(), 4);
        detail::put<std::uint16_t>(ih.data() + 4, kVersion);
        ok_ = std::fwrite(b.data(), 1, b.size(), log_) == b.size() &&
              std::fwrite(ih.data(), 1, ih.size(), idx_) == ih.size();
        offset_ = kHeaderBytes;
        return ok_;
    }
    void close() noexcept {
        if (log_) std::fclose(log_);
        if (idx_) std::fclose(idx_);
        log_ = idx_ = nullptr;
    }
    bool frame(const hal::Frame& f) noexcept {
        const int bpp = f.format == hal::PixelFormat::kLuma8 ? 1 : 3;
        const auto row = static_cast<std::size_t>(f.width * bpp);
        if (!begin(RecordType::kFrame, f.stamp_ns, row * static_cast<std::size_t>(f.height)))
            return false;
        for (int y = 0; y < f.height; ++y) ok_ = ok_ && std::fwrite(f.row(y), 1, row, log_) == row;
        return ok_;
    }
    bool step(const StepRecord& r) noexcept {
        const StepEntry e = entry_of(r);
        return begin(RecordType::kStep, r.stamp_ns, sizeof(e)) &&
               (ok_ = ok_ && std::fwrite(&e, sizeof(e), 1, log_) == 1);
    }
    bool segment(hal::StampNs stamp_ns, const SegmentEntry& e) noexcept {
        return begin(RecordType::kSegment, stamp_ns, sizeof(e)) &&
               (ok_ = ok_ && std::fwrite(&e, sizeof(e), 1, log_) == 1);
    }
    bool can(const hal::CanFrame& f, bool sent) noexcept {
        std::array<std::uint8_t, 16> b{};
        detail::put(b.data(), f.id);
        b[4] = f.dlc;
        b[5] = static_cast<std::uint8_t>((f.extended ? 1 : 0) | (sent ? 2 : 0));
        std::memcpy(b.data() + 8, f.data.data(), 8);
        return begin(RecordType::kCan, f.stamp_ns, b.size()) &&
               (ok_ = ok_ && std::fwrite(b.data(), 1, b.size(), log_) == b.size());
    }
    [[nodiscard]] bool ok() const noexcept { return ok_ && log_; }
    [[nodiscard]] std::uint64_t bytes() const noexcept { return offset_; }

private:
    bool begin(RecordType t, hal::StampNs stamp_ns, std::size_t payload) noexcept {
        if (!log_ || !ok_) return false;
        std::array<std::uint8_t, kRecordHeaderBytes> h{};
        detail::put(h.data(), static_cast<std::uint32_t>(t));
        detail::put(h.data() + 4, static_cast<std::uint32_t>(payload));
        detail::put(h.data() + 8, static_cast<std::int64_t>(stamp_ns));
        std::array<std::uint8_t, kIndexEntryBytes> e{};
        detail::put(e.data(), static_cast<std::int64_t>(stamp_ns));
        detail::put(e.data() + 8, offset_);
        detail::put(e.data() + 16, static_cast<std::uint32_t>(t));
        detail::put(e.data() + 20, static_cast<std::uint32_t>(payload));
        ok_ = std::fwrite(h.data(), 1, h.size(), log_) == h.size() &&
              std::fwrite(e.data(), 1, e.size(), idx_) == e.size();
        offset_ += kRecordHeaderBytes + payload;
        return ok_;
    }

    std::FILE* log_ = nullptr;
    std::FILE* idx_ = nullptr;
    bool ok_ = false;
    std::uint64_t offset_ = 0;
    std::array<char, 1 << 16> log_buf_{};
    std::array<char, 1 << 12> idx_buf_{};
};

}  // namespace solar::drive::log
