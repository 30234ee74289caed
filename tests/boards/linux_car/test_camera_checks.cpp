// CameraV4l2's checks of what a driver answers (camera_v4l2.hpp), as pure functions: the
// negotiated geometry, whether a dequeued buffer holds a whole frame, and its stamp.
#include <gtest/gtest.h>
#include <linux/videodev2.h>

#include <cstdint>

#include "solar/linux_car/camera_v4l2.hpp"

namespace solar::linux_car::test {
namespace {

TEST(CameraChecks, AGeometryNoCameraHasIsRefusedAndAShortStrideIsARow) {
    FrameGeometry g;
    const char* why = "";
    EXPECT_TRUE(check_geometry(320, 240, 0, hal::PixelFormat::kYuyv, g, why));
    EXPECT_EQ(g.stride, 640);
    EXPECT_TRUE(check_geometry(320, 240, 704, hal::PixelFormat::kYuyv, g, why));
    EXPECT_EQ(g.stride, 704);
    EXPECT_FALSE(check_geometry(0, 240, 0, hal::PixelFormat::kLuma8, g, why));
    EXPECT_FALSE(check_geometry(4097, 240, 0, hal::PixelFormat::kLuma8, g, why));
    EXPECT_FALSE(check_geometry(320, 240, 320 * 3 * 5, hal::PixelFormat::kRgb8, g, why));
    EXPECT_NE(std::string(why).find("stride"), std::string::npos);
}

TEST(CameraChecks, ABufferIsAFrameOnlyWhenTheWholeImageIsWrittenAndMapped) {
    const FrameGeometry g{320, 240, 640, hal::PixelFormat::kYuyv};
    const std::uint32_t whole = 640 * 240;
    DequeuedBuffer b{1, whole, 0, 0, 0};
    EXPECT_EQ(judge_buffer(b, 4, whole, g), BufferVerdict::kFrame);
    EXPECT_EQ(judge_buffer(b, 4, whole - 1, g), BufferVerdict::kSkip) << "beyond the mapping";
    b.bytesused = whole - 1;
    EXPECT_EQ(judge_buffer(b, 4, whole, g), BufferVerdict::kSkip) << "truncated";
    b.bytesused = whole;
    b.flags = V4L2_BUF_FLAG_ERROR;
    EXPECT_EQ(judge_buffer(b, 4, whole, g), BufferVerdict::kSkip) << "flagged bad";
    b.flags = 0;
    b.index = 4;
    EXPECT_EQ(judge_buffer(b, 4, whole, g), BufferVerdict::kSkip) << "not a buffer we mapped";
}

TEST(CameraChecks, AStampNoMonotonicClockGivesIsReplacedByNow) {
    DequeuedBuffer b{0, 1, V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC, 12, 500'000};
    EXPECT_EQ(buffer_stamp_ns(b, 99), 12'500'000'000);
    b.tv_sec = 1'000'000'000'000;  // its nanoseconds would overflow (found in review)
    EXPECT_EQ(buffer_stamp_ns(b, 99), 99);
    b.tv_sec = -1;
    EXPECT_EQ(buffer_stamp_ns(b, 99), 99);
    b.tv_sec = 12;
    b.tv_usec = 1'000'000;
    EXPECT_EQ(buffer_stamp_ns(b, 99), 99);
    b.tv_usec = 0;
    b.flags = 0;  // not a monotonic stamp: the time it was dequeued
    EXPECT_EQ(buffer_stamp_ns(b, 99), 99);
}

}  // namespace
}  // namespace solar::linux_car::test
