// `solar replay LOG`: reads a drive log (NAME.slog + NAME.sidx), runs a fresh learner of the
// drive app's configuration over its frames (predict, then learn from the lessons, as the car
// did), with a progress bar and a summary of how the replayed learner compares.
#include "replay_cmd.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "channels_cmd.hpp"
#include "drive/drive_log.hpp"

namespace solar::cli {
namespace {

namespace dl = solar::drive::log;
namespace cfg = solar::drive::config;

drive::Brain g_replay_brain;  // static storage, as on the car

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

int run_replay(const std::string& path, bool json_out, bool quiet) {
    const std::string stem = strip(path);
    std::ifstream logf(stem + ".slog", std::ios::binary);
    if (!logf) {
        std::cerr << "solar replay: cannot open " << stem << ".slog\n";
        return 2;
    }
    std::array<std::uint8_t, dl::kHeaderBytes> hb{};
    logf.read(reinterpret_cast<char*>(hb.data()), hb.size());
    if (!logf || std::memcmp(hb.data(), dl::kLogMagic.data(), 4) != 0) {
        std::cerr << "solar replay: " << stem << ".slog is not a drive log (no SLOG header)\n";
        return 2;
    }
    if (dl::detail::take<std::uint16_t>(hb.data() + 4) != dl::kVersion) {
        std::cerr << "solar replay: " << stem << ".slog has format version "
                  << dl::detail::take<std::uint16_t>(hb.data() + 4) << "; this build reads "
                  << dl::kVersion << "\n";
        return 2;
    }
    const auto width = dl::detail::take<std::int32_t>(hb.data() + 8);
    const auto height = dl::detail::take<std::int32_t>(hb.data() + 12);
    const auto channels = dl::detail::take<std::int32_t>(hb.data() + 16);
    const auto roi_top = dl::detail::take<std::int32_t>(hb.data() + 20);

    // The index; without one (a log cut short), the records are walked instead.
    std::vector<IndexEntry> index;
    std::ifstream idxf(stem + ".sidx", std::ios::binary);
    std::array<std::uint8_t, 16> ih{};
    if (idxf.read(reinterpret_cast<char*>(ih.data()), ih.size()) &&
        std::memcmp(ih.data(), dl::kIndexMagic.data(), 4) == 0) {
        std::array<std::uint8_t, dl::kIndexEntryBytes> e{};
        while (idxf.read(reinterpret_cast<char*>(e.data()), e.size()))
            index.push_back({dl::detail::take<std::int64_t>(e.data()),
                             dl::detail::take<std::uint64_t>(e.data() + 8),
                             dl::detail::take<std::uint32_t>(e.data() + 16),
                             dl::detail::take<std::uint32_t>(e.data() + 20)});
    } else {
        if (!quiet) std::cerr << "solar replay: no index; walking the records\n";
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

    drive::Brain& b = g_replay_brain;
    b.reset();
    const channels::Encoder<channels::Cos2Basis, cfg::SteerLayout> steer_enc(
        cfg::SteerLayout(cfg::kSteerLo, cfg::kSteerHi));
    const channels::Encoder<channels::Cos2Basis, cfg::ThrottleLayout> throttle_enc(
        cfg::ThrottleLayout(cfg::kThrottleLo, cfg::kThrottleHi));
    std::vector<std::uint8_t> frame(static_cast<std::size_t>(width * height * channels));
    bool have_frame = false;
    std::size_t steps = 0, frames = 0, lessons = 0, autonomous = 0, can_frames = 0, bad = 0;
    double se_lesson = 0, n_lesson = 0, se_car = 0, n_car = 0;
    int shown = -1;
    for (std::size_t i = 0; i < index.size(); ++i) {
        const IndexEntry& e = index[i];
        logf.seekg(static_cast<std::streamoff>(e.offset + dl::kRecordHeaderBytes));
        if (e.type == static_cast<std::uint32_t>(dl::RecordType::kFrame)) {
            if (e.bytes != frame.size() ||
                !logf.read(reinterpret_cast<char*>(frame.data()), e.bytes)) {
                ++bad;
                have_frame = false;
                continue;
            }
            have_frame = true;
            ++frames;
        } else if (e.type == static_cast<std::uint32_t>(dl::RecordType::kStep)) {
            dl::StepEntry s;
            if (e.bytes != sizeof(s) || !logf.read(reinterpret_cast<char*>(&s), sizeof(s))) {
                ++bad;
                continue;
            }
            ++steps;
            if (!(s.flags & 8) || !have_frame) continue;  // no new frame in this step
            have_frame = false;
            if (!b.features.compute({frame.data(), width, height, width * channels, channels},
                                    roi_top))
                continue;
            channels::Dense<float, cfg::kSteerChannels> u;
            float pred = 0;
            bool ok = false;
            if (b.steer.predict(b.features.input, u)) {
                const auto sel = learn::select_mode<cfg::kModes>(steer_enc.layout(), u);
                if (sel.ok()) {
                    ok = true;
                    pred = std::clamp(
                        b.regression.refine(sel.mode(), u, b.features.thumb, sel.mode().value),
                        -1.f, 1.f);
                }
            }
            if (s.flags & 1) {  // a lesson: compare first (prequential), then learn
                if (ok) se_lesson += std::pow(pred - s.stick_steer, 2), n_lesson += 1;
                const auto target = std::clamp(s.stick_steer, -1.f, 1.f);
                const auto uo =
                    learn::output_from<float, cfg::kSteerChannels>(steer_enc.encode(target));
                b.steer.update(b.features.input, uo);
                b.throttle.update(b.features.input,
                                  learn::output_from<float, cfg::kThrottleChannels>(
                                      throttle_enc.encode(std::clamp(s.stick_throttle, 0.f, 1.f))));
                b.regression.train(b.features.thumb, target, uo);
                ++lessons;
            } else if ((s.flags & 2) && (s.mode == 2 || s.mode == 3)) {
                ++autonomous;
                if (ok) se_car += std::pow(pred - s.pred_steer, 2), n_car += 1;
            }
        } else if (e.type == static_cast<std::uint32_t>(dl::RecordType::kCan)) {
            ++can_frames;
        }
        const int pct = static_cast<int>(100 * (i + 1) / index.size());
        if (!quiet && pct != shown) {
            shown = pct;
            std::cerr << fmt::format("\r  [{:<40}] {:3d} %",
                                     std::string(static_cast<std::size_t>(pct * 40 / 100), '#'),
                                     pct)
                      << std::flush;
        }
    }
    if (!quiet) std::cerr << "\n";
    const nlohmann::json j = {{"log", stem},
                              {"records", index.size()},
                              {"frames", frames},
                              {"steps", steps},
                              {"lessons", lessons},
                              {"autonomous_steps", autonomous},
                              {"can_frames", can_frames},
                              {"bad_records", bad},
                              {"lesson_rmse", n_lesson > 0 ? std::sqrt(se_lesson / n_lesson) : 0.0},
                              {"lesson_predictions", static_cast<std::uint64_t>(n_lesson)},
                              {"vs_car_rmse", n_car > 0 ? std::sqrt(se_car / n_car) : 0.0},
                              {"autonomous_predictions", static_cast<std::uint64_t>(n_car)}};
    if (json_out) {
        std::cout << j.dump() << "\n";
    } else {
        fmt::print(
            "{}: {} records, {} frames, {} steps ({} lessons, {} autonomous), {} CAN frames, {} "
            "bad\n  steering error on lessons, predicted before learning (RMSE, -1..1): {:.4f}\n"
            "  replayed learner vs the car's own steering when autonomous (RMSE): {:.2e}\n",
            stem, index.size(), frames, steps, lessons, autonomous, can_frames, bad,
            j["lesson_rmse"].get<double>(), j["vs_car_rmse"].get<double>());
    }
    return bad > 0 ? 1 : 0;
}

}  // namespace

void add_replay_command(CLI::App& app) {
    struct Opts {
        std::string log;
        bool json = false, quiet = false;
    };
    auto o = std::make_shared<Opts>();
    auto* c = app.add_subcommand(
        "replay", "Run the drive app's learner over a drive log (NAME.slog + NAME.sidx)");
    c->add_option("LOG", o->log, "The log (NAME, NAME.slog or NAME.sidx)")->required();
    c->add_flag("--json", o->json, "One JSON object on stdout");
    c->add_flag("--quiet", o->quiet, "No progress bar");
    c->callback([o] { exit_code() = run_replay(o->log, o->json, o->quiet); });
}

}  // namespace solar::cli
