// Records the steering dataset: the drive app's loop on host_sim while the person teaches, every
// taught frame logged with its step and, where the road offers more than one way, the ways.
#include "dataset.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "drive/drive_log.hpp"
#include "drive/host_sim/session.hpp"

namespace solar::cli {
namespace {

namespace dl = solar::drive::log;
namespace hs = solar::host_sim;
namespace dh = solar::drive::host_sim;

drive::Brain g_dataset_brain;  // static storage, as on the car

}  // namespace

std::vector<std::string> default_dataset_scenarios() {
    return {"loop", "fork", "obstacle", "lighting", "peers/holdout"};
}

std::vector<DatasetLog> make_dataset(const DatasetOptions& o, std::string& error) {
    std::vector<DatasetLog> logs;
    std::error_code ec;
    std::filesystem::create_directories(o.out, ec);
    if (ec) {
        error = "cannot create " + o.out + ": " + ec.message();
        return {};
    }
    for (const std::string& name : o.scenarios) {
        std::string why;
        const auto sc = hs::load_scenario(hs::resolve_scenario(name), why);
        if (!sc) {
            error = "scenario " + name + ": " + why;
            return {};
        }
        for (const char* role : {"train", "test"}) {
            const bool train = std::string(role) == "train";
            DatasetLog log;
            log.scenario = sc->name;
            log.role = role;
            log.seed = sc->seed + (train ? 0 : o.test_seed_offset);
            log.stem =
                (std::filesystem::path(o.out) / fmt::format("{}_{}", sc->name, role)).string();
            const double teach_s = train ? o.train_s : o.test_s;

            dh::SessionOptions so;
            so.scenario = name;
            so.teach_s = teach_s;
            so.auto_s = 0.05;  // the session ends just after the person would hand over
            so.storage_dir = o.out + "/.models";
            so.route_priors = false;
            so.trace = false;
            so.seed = log.seed;
            auto w = std::make_unique<dl::Writer>();
            bool opened = false, failed = false;
            int shown = -1;
            const auto hook = [&](dh::Devices& dev, dh::Loop& loop, const drive::StepRecord& r) {
                if (r.mode != drive::Mode::kTeach || !r.have_frame || !loop.frame()) return;
                const hs::Simulation& sim = dev.sim;
                if (!opened) {
                    const auto& cam = sim.scenario().camera;
                    const dl::Header h{cam.width,
                                       cam.height,
                                       static_cast<std::uint8_t>(cam.rgb ? 3 : 1),
                                       loop.settings().roi_top_row,
                                       sim.frame_period_ns(),
                                       loop.settings().steer_limit_rad,
                                       loop.settings().max_speed_mps};
                    opened = true;
                    failed = !w->open(log.stem, h);
                }
                if (failed) return;
                failed = !w->frame(*loop.frame()) || !w->step(r);
                ++log.frames;
                const hs::Alternatives& alt = sim.alternatives();
                if (alt.kind != hs::Alternatives::Kind::kNone && alt.count > 0) {
                    dl::SegmentEntry e;
                    e.kind = static_cast<std::uint8_t>(alt.kind);
                    e.count = static_cast<std::uint8_t>(alt.count);
                    e.distance_m = static_cast<float>(alt.distance_m);
                    const double limit = sim.scenario().car.steer_limit_rad;
                    bool person_ok = false;
                    for (int i = 0; i < alt.count; ++i) {
                        const auto v = static_cast<float>(std::clamp(
                            alt.steer_rad[static_cast<std::size_t>(i)] / limit, -1.0, 1.0));
                        e.valid_steer[static_cast<std::size_t>(i)] = v;
                        person_ok = person_ok || std::abs(v - r.stick_steer) <= 0.1f;
                    }
                    failed = failed || !w->segment(r.stamp_ns, e);
                    ++log.multimodal;
                    log.person_valid += person_ok ? 1 : 0;
                }
                const int pct = std::min(100, static_cast<int>(100 * sim.now_s() / teach_s + 0.5));
                if (o.progress && pct != shown && pct <= 100) {
                    shown = pct;
                    std::cerr << fmt::format(
                                     "\r  {:<28} [{:<30}] {:3d} %", sc->name + " " + role,
                                     std::string(static_cast<std::size_t>(pct * 30 / 100), '#'),
                                     pct)
                              << std::flush;
                }
            };
            const dh::SessionResult res = dh::run_session(so, g_dataset_brain, hook);
            if (o.progress) std::cerr << "\n";
            w.reset();  // closes the log and its index
            if (!res.error.empty()) {
                error = sc->name + ": " + res.error;
                return {};
            }
            if (!opened || failed) {
                error = "cannot write the drive log " + log.stem + ".slog";
                return {};
            }
            logs.push_back(log);
        }
    }
    std::filesystem::remove_all(o.out + "/.models", ec);

    nlohmann::json j = {{"fork_within_m", hs::kForkAheadM},
                        {"obstacle_within_m", hs::kObstacleAheadM},
                        {"logs", nlohmann::json::array()}};
    for (const DatasetLog& l : logs)
        j["logs"].push_back(
            {{"scenario", l.scenario},
             {"role", l.role},
             {"log", std::filesystem::path(l.stem).filename().string()},
             {"seed", l.seed},
             {"frames", l.frames},
             {"multimodal_frames", l.multimodal},
             {"person_valid_share",
              l.multimodal ? static_cast<double>(l.person_valid) / static_cast<double>(l.multimodal)
                           : 0.0}});
    std::ofstream(o.out + "/dataset.json") << j.dump(1) << "\n";
    return logs;
}

}  // namespace solar::cli
