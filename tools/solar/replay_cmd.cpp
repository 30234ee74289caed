// `solar replay LOG`: reads a drive log (NAME.slog + NAME.sidx), runs a fresh learner of the
// drive app's configuration over its frames (predict, then learn from the lessons, as the car
// did), with a progress bar and a summary of how the replayed learner compares.
#include "replay_cmd.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "car_learner.hpp"
#include "channels_cmd.hpp"
#include "drive/drive_log.hpp"
#include "log_reader.hpp"

namespace solar::cli {
namespace {

namespace dl = solar::drive::log;

drive::Brain g_replay_brain;  // static storage, as on the car

int run_replay(const std::string& path, bool json_out, bool quiet) {
    CarLearner car(g_replay_brain);
    std::size_t lessons = 0, autonomous = 0;
    double se_lesson = 0, n_lesson = 0, se_car = 0, n_car = 0;
    DriveLogInfo info;  // the walk reads the header before the first step
    const auto step = [&](const features::ImageView* frame, const dl::StepEntry& s) {
        if (!frame || !car.see(*frame, info.roi_top_row)) return;  // no new view
        const std::optional<float> pred = car.steer();
        if (s.flags & 1) {  // a lesson: compare first (prequential), then learn
            if (pred) se_lesson += std::pow(*pred - s.stick_steer, 2), n_lesson += 1;
            car.learn(s.stick_steer, s.stick_throttle);
            ++lessons;
        } else if ((s.flags & 2) && (s.mode == 2 || s.mode == 3)) {
            ++autonomous;
            if (pred) se_car += std::pow(*pred - s.pred_steer, 2), n_car += 1;
        }
    };
    std::string error;
    if (!walk_drive_log(path, !quiet, step, info, error)) {
        std::cerr << "solar replay: " << error << "\n";
        return 2;
    }
    const std::string& stem = info.stem;
    const std::size_t steps = info.steps, frames = info.frames, can_frames = info.can_frames,
                      bad = info.bad_records, records = info.records;
    const nlohmann::json j = {{"log", stem},
                              {"records", records},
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
            stem, records, frames, steps, lessons, autonomous, can_frames, bad,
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
