// Fuzz target: drive logs as the offline tools read them (tools/solar/log_reader.cpp): a .slog
// and its .sidx, or a log without an index (its records walked). The input is split at a length
// in its first two bytes. Properties: every record is counted once (frames, steps, CAN frames,
// segments or bad records, never more than the records there are), and every step handed on
// comes with a frame of the header's size or none.
#include <fuzzer/FuzzedDataProvider.h>

#include <cstdint>
#include <sstream>
#include <string>

#include "fuzz_check.hpp"
#include "solar/log_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 3) return 0;
    const std::size_t split =
        std::min<std::size_t>(size - 2, (std::size_t{data[0]} << 8) | data[1]);
    const bool with_index = split < size - 2;
    std::istringstream log(std::string(reinterpret_cast<const char*>(data + 2), split));
    std::istringstream index(
        std::string(reinterpret_cast<const char*>(data + 2 + split), size - 2 - split));
    solar::cli::DriveLogInfo info;
    std::string error;
    std::size_t steps = 0, segments = 0;
    const bool ok = solar::cli::walk_drive_log(
        log, with_index ? &index : nullptr, "fuzz", false,
        [&](const solar::features::ImageView* frame, const solar::drive::log::StepEntry&) {
            ++steps;
            if (frame)
                SOLAR_FUZZ_REQUIRE(frame->width == info.width && frame->height == info.height &&
                                       frame->channels == info.channels,
                                   "a step's frame has the header's size");
        },
        info, error, [&](const solar::drive::log::SegmentEntry&) { ++segments; },
        std::size_t{1} << 20);
    if (!ok) {
        SOLAR_FUZZ_REQUIRE(!error.empty(), "a log refused says why");
        return 0;
    }
    SOLAR_FUZZ_REQUIRE(steps == info.steps && segments == info.segments, "counted as handed on");
    SOLAR_FUZZ_REQUIRE(
        info.frames + info.steps + info.can_frames + info.segments + info.bad_records <=
            info.records,
        "no record counted twice");
    return 0;
}
