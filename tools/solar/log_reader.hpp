// Walking a drive log (NAME.slog + NAME.sidx, apps/drive/drive_log.hpp) for the offline tools:
// its header, its index (or the records themselves when the index is missing), and each step
// with the frame that came in with it.
#pragma once

#include <cstddef>
#include <functional>
#include <istream>
#include <string>

#include "drive/drive_log.hpp"
#include "solar/features/road_features.hpp"

namespace solar::cli {

struct DriveLogInfo {
    std::string stem;  // the log's path without .slog / .sidx
    int width = 0, height = 0, channels = 0, roi_top_row = 0;
    std::size_t records = 0, frames = 0, steps = 0, can_frames = 0, segments = 0, bad_records = 0;
};

// Called for every step record, in order: `frame` is the image that came in with the step (flag
// 8 and a frame record before it), or nullptr when the step saw no new frame.
using LogStepFn =
    std::function<void(const features::ImageView* frame, const drive::log::StepEntry& step)>;

// Called for every segment label (drive_log.hpp), after the step it labels.
using LogSegmentFn = std::function<void(const drive::log::SegmentEntry& segment)>;

// Reads the log at `path` (NAME, NAME.slog or NAME.sidx). False, with `error` saying why, when it
// is not a drive log this build reads; bad records are counted in `info`, not fatal. `progress`
// draws a progress bar on stderr.
bool walk_drive_log(const std::string& path, bool progress, const LogStepFn& fn, DriveLogInfo& info,
                    std::string& error, const LogSegmentFn& on_segment = {});

// The same from streams: `log` holds NAME.slog, `index` NAME.sidx (nullptr: no index); `stem`
// names the log in messages. Frames larger than `max_frame_bytes` are refused (a header's size
// is checked before anything is allocated for it).
bool walk_drive_log(std::istream& log, std::istream* index, const std::string& stem, bool progress,
                    const LogStepFn& fn, DriveLogInfo& info, std::string& error,
                    const LogSegmentFn& on_segment = {},
                    std::size_t max_frame_bytes = std::size_t{8192} * 8192 * 3);

}  // namespace solar::cli
