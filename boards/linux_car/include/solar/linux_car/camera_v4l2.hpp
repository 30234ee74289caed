// The car's camera through V4L2 (/dev/videoN): mmap streaming in YUYV, GREY or RGB24, driver
// timestamps (monotonic), always the newest frame (older queued ones are returned to the
// driver unread), and reopening after a device error or an unplug.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

#include "solar/hal/interfaces.hpp"

namespace solar::linux_car {

struct CameraConfig {
    int width = 320, height = 240;
    hal::PixelFormat format = hal::PixelFormat::kYuyv;
    int fps = 30;
};

// The frame geometry a driver settled on (VIDIOC_S_FMT's answer), checked: at most
// kMaxSide pixels a side, a stride of at least a row of pixels (0 means exactly a row).
struct FrameGeometry {
    int width = 0, height = 0, stride = 0;
    hal::PixelFormat format = hal::PixelFormat::kYuyv;
};
inline constexpr int kMaxSide = 4096;
// False (with `why`) when the driver's answer is no frame the car can use: a side of 0 or
// above kMaxSide, or a stride shorter than a row (or absurdly longer: above 4 rows).
[[nodiscard]] bool check_geometry(std::uint32_t width, std::uint32_t height,
                                  std::uint32_t bytes_per_line, hal::PixelFormat format,
                                  FrameGeometry& out, const char*& why) noexcept;

// What VIDIOC_DQBUF said about a buffer.
struct DequeuedBuffer {
    std::uint32_t index = 0, bytesused = 0, flags = 0;
    std::int64_t tv_sec = 0, tv_usec = 0;
};
enum class BufferVerdict : std::uint8_t { kFrame, kSkip };
// Whether a dequeued buffer is a frame: not flagged bad, not empty, one of the `n_buffers`
// mapped, and holding a whole image (stride x height) inside both what the driver wrote and
// what was mapped (`mapped_bytes`). A truncated or oversized one is skipped, never read.
[[nodiscard]] BufferVerdict judge_buffer(const DequeuedBuffer& b, int n_buffers,
                                         std::size_t mapped_bytes, const FrameGeometry& g) noexcept;
// The frame's stamp: the driver's when it is monotonic (V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC),
// else `now_ns`.
[[nodiscard]] hal::StampNs buffer_stamp_ns(const DequeuedBuffer& b, hal::StampNs now_ns) noexcept;

class CameraV4l2 {
public:
    static constexpr int kBuffers = 4;

    CameraV4l2(std::string_view device, const CameraConfig& c) noexcept;
    ~CameraV4l2();
    CameraV4l2(const CameraV4l2&) = delete;
    CameraV4l2& operator=(const CameraV4l2&) = delete;

    // Opens, negotiates (the driver may pick another size: see width()/height()), maps the
    // buffers and starts streaming. kIoError / kInvalidArgument with error() saying why.
    hal::Status open() noexcept;
    [[nodiscard]] std::optional<hal::Frame> try_latest() noexcept;
    [[nodiscard]] std::optional<hal::Frame> wait_latest(hal::StampNs deadline_ns) noexcept;

    [[nodiscard]] bool streaming() const noexcept { return fd_ >= 0; }
    [[nodiscard]] int width() const noexcept { return width_; }
    [[nodiscard]] int height() const noexcept { return height_; }
    [[nodiscard]] int stride_bytes() const noexcept { return stride_; }
    [[nodiscard]] std::uint32_t device_errors() const noexcept { return errors_; }
    [[nodiscard]] std::uint32_t reopens() const noexcept { return reopens_; }
    [[nodiscard]] std::uint64_t frames_skipped() const noexcept { return skipped_; }
    [[nodiscard]] std::string_view error() const noexcept { return error_.data(); }

private:
    void close_device() noexcept;
    void fail(const char* what) noexcept;
    bool requeue(int index) noexcept;

    std::array<char, 128> path_{};
    CameraConfig cfg_;
    int fd_ = -1;
    int width_ = 0, height_ = 0, stride_ = 0;
    std::array<void*, kBuffers> mem_{};
    std::array<std::size_t, kBuffers> len_{};
    int n_buffers_ = 0;
    int held_ = -1;  // the buffer behind the frame last returned (the caller may still read it)
    std::uint64_t sequence_ = 0, skipped_ = 0;
    std::uint32_t errors_ = 0, reopens_ = 0;
    hal::StampNs last_open_try_ns_ = 0;
    std::array<char, 200> error_{};
};
static_assert(hal::Camera<CameraV4l2>);

}  // namespace solar::linux_car
