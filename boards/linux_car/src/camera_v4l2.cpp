// CameraV4l2: the V4L2 capture API (VIDIOC_S_FMT, S_PARM, REQBUFS/QUERYBUF/mmap, QBUF/DQBUF,
// STREAMON), non-blocking; every waiting buffer is dequeued and only the newest kept.
#include "solar/linux_car/camera_v4l2.hpp"

#include "solar/posix/clock_monotonic.hpp"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace solar::linux_car {
namespace {
using posix::monotonic_ns;
int xioctl(int fd, unsigned long req, void* arg) noexcept {
    int r;
    do r = ::ioctl(fd, req, arg);
    while (r < 0 && errno == EINTR);
    return r;
}
std::uint32_t fourcc(hal::PixelFormat f) noexcept {
    switch (f) {
        case hal::PixelFormat::kYuyv:
            return V4L2_PIX_FMT_YUYV;
        case hal::PixelFormat::kLuma8:
            return V4L2_PIX_FMT_GREY;
        case hal::PixelFormat::kRgb8:
            return V4L2_PIX_FMT_RGB24;
    }
    return V4L2_PIX_FMT_YUYV;
}
}  // namespace

bool check_geometry(std::uint32_t width, std::uint32_t height, std::uint32_t bytes_per_line,
                    hal::PixelFormat format, FrameGeometry& out, const char*& why) noexcept {
    if (width == 0 || height == 0 || width > kMaxSide || height > kMaxSide) {
        why = "the driver chose a frame size of 0 or above 4096 pixels a side";
        return false;
    }
    const std::uint32_t row = width * static_cast<std::uint32_t>(hal::bytes_per_pixel(format));
    const std::uint32_t stride = bytes_per_line < row ? row : bytes_per_line;
    if (stride > 4 * row) {
        why = "the driver chose a stride of more than four rows of pixels";
        return false;
    }
    out = {static_cast<int>(width), static_cast<int>(height), static_cast<int>(stride), format};
    return true;
}

BufferVerdict judge_buffer(const DequeuedBuffer& b, int n_buffers, std::size_t mapped_bytes,
                           const FrameGeometry& g) noexcept {
    if ((b.flags & V4L2_BUF_FLAG_ERROR) || b.bytesused == 0 || n_buffers <= 0 ||
        b.index >= static_cast<std::uint32_t>(n_buffers))
        return BufferVerdict::kSkip;
    const std::size_t need =
        static_cast<std::size_t>(g.stride) * static_cast<std::size_t>(g.height);
    if (need == 0 || b.bytesused < need || mapped_bytes < need) return BufferVerdict::kSkip;
    return BufferVerdict::kFrame;
}

hal::StampNs buffer_stamp_ns(const DequeuedBuffer& b, hal::StampNs now_ns) noexcept {
    if ((b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) != V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC)
        return now_ns;
    // A stamp no monotonic clock gives (negative, beyond 285 years of uptime, where the
    // nanoseconds would overflow, or microseconds of a second): the driver's bug, not a time.
    if (b.tv_sec < 0 || b.tv_sec > 9'000'000'000LL || b.tv_usec < 0 || b.tv_usec >= 1'000'000)
        return now_ns;
    return b.tv_sec * hal::kNsPerS + b.tv_usec * 1000;
}

CameraV4l2::CameraV4l2(std::string_view device, const CameraConfig& c) noexcept : cfg_(c) {
    std::snprintf(path_.data(), path_.size(), "%.*s", static_cast<int>(device.size()),
                  device.data());
}

CameraV4l2::~CameraV4l2() {
    close_device();
}

void CameraV4l2::fail(const char* what) noexcept {
    std::snprintf(error_.data(), error_.size(), "%s: %s: %s", path_.data(), what,
                  std::strerror(errno));
}

void CameraV4l2::close_device() noexcept {
    if (fd_ >= 0) {
        v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        (void)xioctl(fd_, VIDIOC_STREAMOFF, &type);
    }
    for (int i = 0; i < n_buffers_; ++i)
        if (mem_[static_cast<std::size_t>(i)] != MAP_FAILED && mem_[static_cast<std::size_t>(i)])
            ::munmap(mem_[static_cast<std::size_t>(i)], len_[static_cast<std::size_t>(i)]);
    mem_.fill(nullptr);
    n_buffers_ = 0;
    held_ = -1;
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
}

hal::Status CameraV4l2::open() noexcept {
    close_device();
    error_[0] = '\0';
    last_open_try_ns_ = monotonic_ns();
    const int fd = ::open(path_.data(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        fail("cannot open");
        return hal::Status::kIoError;
    }
    fd_ = fd;
    v4l2_capability cap{};
    if (xioctl(fd, VIDIOC_QUERYCAP, &cap) < 0) {
        fail("not a V4L2 device");
        close_device();
        return hal::Status::kIoError;
    }
    const std::uint32_t caps =
        (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
        errno = ENOTSUP;
        fail("no video capture with streaming");
        close_device();
        return hal::Status::kInvalidArgument;
    }
    v4l2_format fmt{};
    fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    fmt.fmt.pix.width = static_cast<std::uint32_t>(cfg_.width);
    fmt.fmt.pix.height = static_cast<std::uint32_t>(cfg_.height);
    fmt.fmt.pix.pixelformat = fourcc(cfg_.format);
    fmt.fmt.pix.field = V4L2_FIELD_NONE;
    if (xioctl(fd, VIDIOC_S_FMT, &fmt) < 0) {
        fail("VIDIOC_S_FMT");
        close_device();
        return hal::Status::kIoError;
    }
    if (fmt.fmt.pix.pixelformat != fourcc(cfg_.format)) {
        errno = ENOTSUP;
        fail("the camera does not offer the configured pixel format");
        close_device();
        return hal::Status::kInvalidArgument;
    }
    FrameGeometry g;
    const char* why = "";
    if (!check_geometry(fmt.fmt.pix.width, fmt.fmt.pix.height, fmt.fmt.pix.bytesperline,
                        cfg_.format, g, why)) {
        errno = EINVAL;
        fail(why);
        close_device();
        return hal::Status::kInvalidArgument;
    }
    width_ = g.width;
    height_ = g.height;
    stride_ = g.stride;
    v4l2_streamparm parm{};
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    parm.parm.capture.timeperframe = {1, static_cast<std::uint32_t>(cfg_.fps)};
    (void)xioctl(fd, VIDIOC_S_PARM, &parm);  // not every driver lets the rate be set
    v4l2_requestbuffers req{};
    req.count = kBuffers;
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    if (xioctl(fd, VIDIOC_REQBUFS, &req) < 0 || req.count < 2) {
        fail("VIDIOC_REQBUFS");
        close_device();
        return hal::Status::kIoError;
    }
    n_buffers_ = static_cast<int>(req.count < kBuffers ? req.count : kBuffers);
    for (int i = 0; i < n_buffers_; ++i) {
        v4l2_buffer b{};
        b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        b.memory = V4L2_MEMORY_MMAP;
        b.index = static_cast<std::uint32_t>(i);
        if (xioctl(fd, VIDIOC_QUERYBUF, &b) < 0) {
            fail("VIDIOC_QUERYBUF");
            close_device();
            return hal::Status::kIoError;
        }
        const auto at = static_cast<std::size_t>(i);
        len_[at] = b.length;
        mem_[at] = ::mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd, b.m.offset);
        if (mem_[at] == MAP_FAILED) {
            fail("mmap");
            close_device();
            return hal::Status::kIoError;
        }
        if (!requeue(i)) {
            fail("VIDIOC_QBUF");
            close_device();
            return hal::Status::kIoError;
        }
    }
    v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(fd, VIDIOC_STREAMON, &type) < 0) {
        fail("VIDIOC_STREAMON");
        close_device();
        return hal::Status::kIoError;
    }
    return hal::Status::kOk;
}

bool CameraV4l2::requeue(int index) noexcept {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = static_cast<std::uint32_t>(index);
    return xioctl(fd_, VIDIOC_QBUF, &b) == 0;
}

std::optional<hal::Frame> CameraV4l2::try_latest() noexcept {
    if (fd_ < 0) {
        // Gone: try again twice a second (the loop's failsafe acts meanwhile).
        if (monotonic_ns() - last_open_try_ns_ < hal::kNsPerS / 2) return std::nullopt;
        if (open() != hal::Status::kOk) return std::nullopt;
        ++reopens_;
    }
    int newest = -1;
    DequeuedBuffer got{};
    const FrameGeometry g{width_, height_, stride_, cfg_.format};
    while (true) {
        v4l2_buffer b{};
        b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        b.memory = V4L2_MEMORY_MMAP;
        if (xioctl(fd_, VIDIOC_DQBUF, &b) < 0) {
            if (errno == EAGAIN) break;
            ++errors_;  // EIO, ENODEV (unplugged), EPIPE...: start again
            fail("VIDIOC_DQBUF");
            close_device();
            return std::nullopt;
        }
        const DequeuedBuffer d{b.index, b.bytesused, b.flags, b.timestamp.tv_sec,
                               b.timestamp.tv_usec};
        const std::size_t mapped = b.index < static_cast<std::uint32_t>(n_buffers_)
                                       ? len_[static_cast<std::size_t>(b.index)]
                                       : 0;
        if (judge_buffer(d, n_buffers_, mapped, g) != BufferVerdict::kFrame) {
            ++skipped_;  // flagged bad, empty, truncated: no frame
            if (b.index < static_cast<std::uint32_t>(n_buffers_))
                (void)requeue(static_cast<int>(b.index));
            continue;
        }
        if (newest >= 0) {
            ++skipped_;  // an older frame nobody will read: back to the driver
            (void)requeue(newest);
        }
        newest = static_cast<int>(b.index);
        got = d;
    }
    if (newest < 0) return std::nullopt;
    if (held_ >= 0) (void)requeue(held_);
    held_ = newest;
    const hal::StampNs stamp = buffer_stamp_ns(got, monotonic_ns());
    return hal::Frame{static_cast<const std::uint8_t*>(mem_[static_cast<std::size_t>(newest)]),
                      width_,
                      height_,
                      stride_,
                      cfg_.format,
                      stamp,
                      ++sequence_};
}

std::optional<hal::Frame> CameraV4l2::wait_latest(hal::StampNs deadline_ns) noexcept {
    while (true) {
        if (auto f = try_latest()) return f;
        const hal::StampNs left = deadline_ns - monotonic_ns();
        if (left <= 0) return std::nullopt;
        if (fd_ < 0) {
            // No device: sleep to the deadline or the next reopen attempt, whichever is first.
            const hal::StampNs retry = last_open_try_ns_ + hal::kNsPerS / 2 - monotonic_ns();
            const hal::StampNs nap = retry > 0 && retry < left ? retry : left;
            const timespec t{static_cast<time_t>(nap / hal::kNsPerS),
                             static_cast<long>(nap % hal::kNsPerS)};
            ::nanosleep(&t, nullptr);
            continue;
        }
        pollfd p{fd_, POLLIN, 0};
        const int ms = static_cast<int>((left + hal::kNsPerMs - 1) / hal::kNsPerMs);
        if (::poll(&p, 1, ms) < 0 && errno != EINTR) return std::nullopt;
        if (p.revents & (POLLERR | POLLHUP)) {
            ++errors_;
            errno = EIO;
            fail("poll");
            close_device();
        }
    }
}

}  // namespace solar::linux_car
