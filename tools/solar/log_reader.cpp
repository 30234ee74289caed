// Walking a drive log for the offline tools (replay, fxcompare).
#include "log_reader.hpp"

#include <fmt/format.h>

#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <vector>

namespace solar::cli {
namespace {

namespace dl = solar::drive::log;

struct IndexEntry {
    std::int64_t stamp_ns;
    std::uint64_t offset;
    std::uint32_t type, bytes;
};

std::string strip(const std::string& path) {
    for (const char* ext : {".slog", ".sidx"})
        if (path.size() > 5 && path.compare(path.size() - 5, 5, ext) == 0)
            return path.substr(0, path.size() - 5);
    return path;
}

}  // namespace

bool walk_drive_log(const std::string& path, bool progress, const LogStepFn& fn, DriveLogInfo& info,
                    std::string& error, const LogSegmentFn& on_segment) {
    const std::string stem = strip(path);
    std::ifstream logf(stem + ".slog", std::ios::binary);
    if (!logf) {
        info = {};
        info.stem = stem;
        error = "cannot open " + stem + ".slog";
        return false;
    }
    std::ifstream idxf(stem + ".sidx", std::ios::binary);
    return walk_drive_log(logf, idxf ? &idxf : nullptr, stem, progress, fn, info, error,
                          on_segment);
}

bool walk_drive_log(std::istream& logf, std::istream* idxf, const std::string& stem, bool progress,
                    const LogStepFn& fn, DriveLogInfo& info, std::string& error,
                    const LogSegmentFn& on_segment, std::size_t max_frame_bytes) {
    info = {};
    info.stem = stem;
    std::array<std::uint8_t, dl::kHeaderBytes> hb{};
    logf.read(reinterpret_cast<char*>(hb.data()), hb.size());
    if (!logf || std::memcmp(hb.data(), dl::kLogMagic.data(), 4) != 0) {
        error = stem + ".slog is not a drive log (no SLOG header)";
        return false;
    }
    if (const auto v = dl::detail::take<std::uint16_t>(hb.data() + 4); v != dl::kVersion) {
        error = fmt::format("{}.slog has format version {}; this build reads {}", stem, v,
                            dl::kVersion);
        return false;
    }
    info.width = dl::detail::take<std::int32_t>(hb.data() + 8);
    info.height = dl::detail::take<std::int32_t>(hb.data() + 12);
    info.channels = dl::detail::take<std::int32_t>(hb.data() + 16);
    info.roi_top_row = dl::detail::take<std::int32_t>(hb.data() + 20);
    if (info.width <= 0 || info.height <= 0 || info.width > 8192 || info.height > 8192 ||
        (info.channels != 1 && info.channels != 2 && info.channels != 3)) {
        error = fmt::format("{}.slog has an impossible frame size {} x {} x {}", stem, info.width,
                            info.height, info.channels);
        return false;
    }
    const std::size_t frame_bytes = static_cast<std::size_t>(info.width) *
                                    static_cast<std::size_t>(info.height) *
                                    static_cast<std::size_t>(info.channels);
    if (frame_bytes > max_frame_bytes) {
        error = fmt::format("{}.slog has frames of {} bytes; at most {} are read", stem,
                            frame_bytes, max_frame_bytes);
        return false;
    }

    // The index; without one (a log cut short), the records are walked instead.
    std::vector<IndexEntry> index;
    std::array<std::uint8_t, 16> ih{};
    if (idxf && idxf->read(reinterpret_cast<char*>(ih.data()), ih.size()) &&
        std::memcmp(ih.data(), dl::kIndexMagic.data(), 4) == 0) {
        std::array<std::uint8_t, dl::kIndexEntryBytes> e{};
        while (idxf->read(reinterpret_cast<char*>(e.data()), e.size()))
            index.push_back({dl::detail::take<std::int64_t>(e.data()),
                             dl::detail::take<std::uint64_t>(e.data() + 8),
                             dl::detail::take<std::uint32_t>(e.data() + 16),
                             dl::detail::take<std::uint32_t>(e.data() + 20)});
    } else {
        if (progress) std::cerr << stem << ": no index; walking the records\n";
        std::array<std::uint8_t, dl::kRecordHeaderBytes> rh{};
        std::uint64_t off = dl::kHeaderBytes;
        while (logf.read(reinterpret_cast<char*>(rh.data()), rh.size())) {
            const auto bytes = dl::detail::take<std::uint32_t>(rh.data() + 4);
            index.push_back({dl::detail::take<std::int64_t>(rh.data() + 8), off,
                             dl::detail::take<std::uint32_t>(rh.data()), bytes});
            off += dl::kRecordHeaderBytes + bytes;
            logf.seekg(static_cast<std::streamoff>(off));
        }
        logf.clear();
    }
    info.records = index.size();

    std::vector<std::uint8_t> frame(frame_bytes);
    const features::ImageView view{frame.data(), info.width, info.height,
                                   info.width * info.channels, info.channels};
    bool have_frame = false;
    int shown = -1;
    for (std::size_t i = 0; i < index.size(); ++i) {
        const IndexEntry& e = index[i];
        logf.clear();  // a bad record before (read past the end) must not spoil the ones after
        logf.seekg(static_cast<std::streamoff>(e.offset + dl::kRecordHeaderBytes));
        if (e.type == static_cast<std::uint32_t>(dl::RecordType::kFrame)) {
            if (e.bytes != frame.size() ||
                !logf.read(reinterpret_cast<char*>(frame.data()), e.bytes)) {
                ++info.bad_records;
                have_frame = false;
                continue;
            }
            have_frame = true;
            ++info.frames;
        } else if (e.type == static_cast<std::uint32_t>(dl::RecordType::kStep)) {
            dl::StepEntry s;
            if (e.bytes != sizeof(s) || !logf.read(reinterpret_cast<char*>(&s), sizeof(s))) {
                ++info.bad_records;
                continue;
            }
            ++info.steps;
            const bool fresh = (s.flags & 8) && have_frame;
            if (fresh) have_frame = false;
            fn(fresh ? &view : nullptr, s);
        } else if (e.type == static_cast<std::uint32_t>(dl::RecordType::kCan)) {
            ++info.can_frames;
        } else if (e.type == static_cast<std::uint32_t>(dl::RecordType::kSegment)) {
            dl::SegmentEntry g;
            const bool read =
                e.bytes == sizeof(g) && logf.read(reinterpret_cast<char*>(&g), sizeof(g));
            bool finite = true;
            for (const float v : g.valid_steer) finite = finite && std::isfinite(v);
            if (!read || (g.kind != 1 && g.kind != 2) || g.count == 0 ||
                g.count > g.valid_steer.size() || !finite) {
                ++info.bad_records;
                continue;
            }
            ++info.segments;
            if (on_segment) on_segment(g);
        }
        const int pct = static_cast<int>(100 * (i + 1) / index.size());
        if (progress && pct != shown) {
            shown = pct;
            std::cerr << fmt::format("\r  [{:<40}] {:3d} %",
                                     std::string(static_cast<std::size_t>(pct * 40 / 100), '#'),
                                     pct)
                      << std::flush;
        }
    }
    if (progress) std::cerr << "\n";
    return true;
}

}  // namespace solar::cli
