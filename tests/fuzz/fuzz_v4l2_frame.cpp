// Fuzz target: the V4L2 frame path: what a driver answers (VIDIOC_S_FMT's size and stride,
// VIDIOC_DQBUF's bytes used, flags, index and stamp) through linux_car's checks
// (camera_v4l2.hpp: check_geometry, judge_buffer, buffer_stamp_ns) into what the drive loop does
// with a frame: the road features and the person tracker. The mapped buffer is exactly as long
// as the input says, so a read past it is AddressSanitizer's finding. Properties: a frame passed
// on fits in what was mapped and written; the features either compute or refuse; the tracker's
// box stays finite.
#include <fuzzer/FuzzedDataProvider.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "drive/brain.hpp"
#include "drive/drive_loop.hpp"
#include "drive/follow.hpp"
#include "fuzz_check.hpp"
#include "solar/linux_car/camera_v4l2.hpp"

namespace {
using namespace solar;
constexpr std::uint32_t kFlagError = 0x40, kStampMonotonic = 0x2000;  // V4L2_BUF_FLAG_*
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static auto* brain = new drive::Brain();
    static auto* follower = new drive::Follower();
    FuzzedDataProvider in(data, size);
    // Mostly the sizes a camera offers, sometimes anything.
    const bool odd = in.ConsumeIntegralInRange<int>(0, 3) == 0;
    // The tracker costs some 300 times what the rest does in this build (its fields are the same
    // size whatever the frame; Eigen's small fixed-size loops are not inlined under the
    // sanitizers): one input in 256 also goes through it, chosen by `input_hash` (fuzz_check.hpp
    // says why not a byte of the input).
    const bool track = (fuzz::input_hash(data, size) >> 24) == 0;
    // (Up to the car's 320 x 240: every pixel costs a fuzzing run time, and the checks do not
    // depend on the size but at the edges, which `odd` reaches.)
    const std::uint32_t width = odd ? in.ConsumeIntegralInRange<std::uint32_t>(0, 5000)
                                    : 8 * in.ConsumeIntegralInRange<std::uint32_t>(1, 40);
    const std::uint32_t height = odd ? in.ConsumeIntegralInRange<std::uint32_t>(0, 5000)
                                     : 8 * in.ConsumeIntegralInRange<std::uint32_t>(1, 30);
    const auto format = static_cast<hal::PixelFormat>(in.ConsumeIntegralInRange<int>(0, 2));
    const std::uint32_t bpl = in.ConsumeBool() ? 0 : in.ConsumeIntegral<std::uint32_t>() % 20000;
    linux_car::FrameGeometry g;
    const char* why = "";
    if (!linux_car::check_geometry(width, height, bpl, format, g, why)) {
        SOLAR_FUZZ_REQUIRE(why && *why, "a refused geometry says why");
        return 0;
    }
    SOLAR_FUZZ_REQUIRE(g.width > 0 && g.height > 0 && g.width <= linux_car::kMaxSide &&
                           g.height <= linux_car::kMaxSide &&
                           g.stride >= g.width * hal::bytes_per_pixel(format),
                       "a usable geometry");
    const std::size_t full =
        static_cast<std::size_t>(g.stride) * static_cast<std::size_t>(g.height);
    linux_car::DequeuedBuffer b;
    b.index = in.ConsumeIntegralInRange<std::uint32_t>(0, 5);
    const int n_buffers = in.ConsumeIntegralInRange<int>(0, 4);
    b.flags = (in.ConsumeBool() ? kStampMonotonic : 0) |
              (in.ConsumeIntegralInRange<int>(0, 7) == 0 ? kFlagError : 0);
    // Stamps: any, and often the edges (where the nanoseconds would overflow).
    constexpr std::int64_t kEdges[] = {
        0,       -1,        9'000'000'000, 9'000'000'001, 9'223'372'036,
        999'999, 1'000'000, INT64_MAX,     INT64_MIN};
    b.tv_sec = in.ConsumeBool() ? kEdges[in.ConsumeIntegralInRange<std::size_t>(0, 8)]
                                : in.ConsumeIntegral<std::int64_t>();
    b.tv_usec = in.ConsumeBool() ? kEdges[in.ConsumeIntegralInRange<std::size_t>(0, 8)]
                                 : in.ConsumeIntegral<std::int64_t>();
    // Mapped and written: usually the whole image, sometimes short or long by a little.
    const auto near = [&](std::size_t n) {
        const int how = in.ConsumeIntegralInRange<int>(0, 3);
        if (how == 0) return n > 0 ? in.ConsumeIntegralInRange<std::size_t>(0, n - 1) : n;
        if (how == 1) return n + in.ConsumeIntegralInRange<std::size_t>(0, 4096);
        return n;
    };
    // At most 1 MB mapped (a 640 x 480 RGB frame): larger frames are judged, then skipped.
    const std::size_t mapped = std::min<std::size_t>(near(full), std::size_t{1} << 20);
    b.bytesused = static_cast<std::uint32_t>(std::min<std::size_t>(near(full), 0xFFFFFFFFu));
    if (linux_car::judge_buffer(b, n_buffers, mapped, g) != linux_car::BufferVerdict::kFrame)
        return 0;
    SOLAR_FUZZ_REQUIRE(full <= mapped && full <= b.bytesused && b.index < 4u,
                       "a frame lies inside what was mapped and written");
    const hal::StampNs stamp = linux_car::buffer_stamp_ns(b, 12345);
    SOLAR_FUZZ_REQUIRE(stamp >= 0, "a stamp is a time since boot");

    std::vector<std::uint8_t> pixels(mapped);
    const std::vector<std::uint8_t> rest = in.ConsumeRemainingBytes<std::uint8_t>();
    for (std::size_t i = 0; i < pixels.size(); i += std::max<std::size_t>(rest.size(), 1))
        std::memcpy(pixels.data() + i, rest.empty() ? pixels.data() : rest.data(),
                    rest.empty() ? 0 : std::min(rest.size(), pixels.size() - i));
    const hal::Frame frame{pixels.data(), g.width, g.height, g.stride, format, stamp, 1};
    const features::ImageView view = drive::frame_view(frame);
    (void)brain->features.compute(view, static_cast<int>(rest.size() % 200));

    drive::FollowSettings fs;
    fs.enabled = true;
    fs.start_box = {static_cast<float>(g.width) / 4, static_cast<float>(g.height) / 4,
                    static_cast<float>(g.width) / 3, static_cast<float>(g.height) / 2};
    if (!track) return 0;
    follower->reset();
    if (follower->start(view, fs)) {
        (void)follower->observe(view, fs);
        const track::Box& box = follower->last().box;
        SOLAR_FUZZ_REQUIRE(std::isfinite(box.x) && std::isfinite(box.y) && std::isfinite(box.w) &&
                               std::isfinite(box.h),
                           "the tracked box stays finite");
    }
    return 0;
}
