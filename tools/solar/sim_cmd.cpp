// `solar sim render|teacher`: the host_sim world driven by its teacher, as a sanity check.
#include "sim_cmd.hpp"

#include <fmt/format.h>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <solar/host_sim/board.hpp>
#include <solar/host_sim/map_view.hpp>

#include "channels_cmd.hpp"

namespace solar::cli {
namespace {

namespace hs = solar::host_sim;
using nlohmann::json;

std::optional<hs::Scenario> load(const std::string& name) {
    std::string error;
    auto sc = hs::load_scenario(hs::resolve_scenario(name), error);
    if (!sc) std::cerr << "solar sim: " << error << "\n";
    return sc;
}

json metrics_json(const hs::Scenario& sc, const hs::Metrics& m) {
    json forks = json::array();
    int correct = 0;
    for (const auto& f : m.forks) {
        forks.push_back({{"taken", f.taken}, {"planned", f.planned}});
        if (f.taken == f.planned) ++correct;
    }
    const double width = sc.roads.roads.front().width_m;
    return {{"scenario", sc.name},
            {"elapsed_s", m.elapsed_s},
            {"distance_m", m.distance_m},
            {"laps", m.laps},
            {"mean_abs_offset_m", m.mean_abs_offset_m},
            {"max_abs_offset_m", m.max_abs_offset_m},
            {"road_width_m", width},
            {"mean_abs_heading_err_rad", m.mean_abs_heading_err_rad},
            {"offroad_s", m.offroad_s},
            {"collisions", m.collisions},
            {"interventions", m.interventions},
            {"autonomy_pct", m.autonomy_pct},
            {"fork_passages", static_cast<int>(m.forks.size())},
            {"fork_correct", correct},
            {"forks", forks},
            {"follow_in_band_share", m.follow_in_band_share},
            {"mean_follow_distance_m", m.mean_follow_distance_m}};
}

int run_teacher(const std::string& scenario, double seconds, bool as_json) {
    auto sc = load(scenario);
    if (!sc) return 2;
    const std::string tmp = std::filesystem::temp_directory_path().string();
    hs::HostSimBoard::Devices d(std::move(*sc), tmp, false);
    while (d.sim.now_s() < seconds) hs::step_manual(d);
    const json j = metrics_json(d.sim.scenario(), d.sim.metrics());
    if (as_json) {
        std::cout << j.dump() << "\n";
    } else {
        fmt::print(
            "{}: {:.0f} s, {:.0f} m, {} laps, mean |offset| {:.3f} m (road {:.1f} m), "
            "off-road {:.2f} s, collisions {}, forks {}/{} as planned\n",
            d.sim.scenario().name, j["elapsed_s"].get<double>(), j["distance_m"].get<double>(),
            j["laps"].get<int>(), j["mean_abs_offset_m"].get<double>(),
            j["road_width_m"].get<double>(), j["offroad_s"].get<double>(),
            j["collisions"].get<int>(), j["fork_correct"].get<int>(),
            j["fork_passages"].get<int>());
    }
    return 0;
}

int run_render(const std::string& scenario, const std::string& out, double seconds, int every) {
    auto sc = load(scenario);
    if (!sc) return 2;
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec) {
        std::cerr << "solar sim render: cannot create " << out << ": " << ec.message() << "\n";
        return 2;
    }
    hs::HostSimBoard::Devices d(std::move(*sc), out, true);
    const auto& cam = d.sim.scenario().camera;
    cv::VideoWriter video(out + "/frames.avi", cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), cam.fps,
                          {cam.width * 4, cam.height * 4}, true);
    int written = 0;
    std::uint64_t last = 0;
    while (d.sim.now_s() < seconds) {
        hs::step_manual(d);
        const auto f = d.camera.try_latest();
        if (!f || f->sequence == last) continue;
        last = f->sequence;
        cv::Mat img(f->height, f->width, cam.rgb ? CV_8UC3 : CV_8UC1,
                    const_cast<std::uint8_t*>(f->data), static_cast<std::size_t>(f->stride_bytes));
        cv::Mat bgr, big;
        if (cam.rgb)
            cv::cvtColor(img, bgr, cv::COLOR_RGB2BGR);
        else
            cv::cvtColor(img, bgr, cv::COLOR_GRAY2BGR);
        cv::resize(bgr, big, {cam.width * 4, cam.height * 4}, 0, 0, cv::INTER_NEAREST);
        if (video.isOpened()) video.write(big);
        if (f->sequence % static_cast<std::uint64_t>(every) == 1 || every == 1) {
            // OpenCV writes BGR: the converted frame for colour, the luma itself for grey.
            cv::imwrite(fmt::format("{}/frame_{:05d}.png", out, f->sequence), cam.rgb ? bgr : img);
            ++written;
        }
    }
    const cv::Mat map = hs::top_down_map(d.sim);
    cv::imwrite(out + "/map.png", map);
    const hs::Metrics m = d.sim.metrics();
    fmt::print("{}: {} frames, {} PNGs, {}/frames.avi, {}/map.png; off-road {:.2f} s, {} laps\n",
               d.sim.scenario().name, d.sim.frame_sequence(), written, out, out, m.offroad_s,
               m.laps);
    return 0;
}

}  // namespace

void add_sim_command(CLI::App& app) {
    auto* sim = app.add_subcommand("sim", "The host_sim world: render scenarios, run the teacher");
    sim->require_subcommand(1);

    struct Options {
        std::string scenario = "loop";
        std::string out;
        double seconds = 30;
        int every = 15;
        bool json = false;
    };
    auto o = std::make_shared<Options>();
    const std::string help =
        "Scenario: a shipped name (loop, fork, obstacle, person, lighting) or a JSON file";

    auto* render = sim->add_subcommand("render", "Frames as PNG, a video and a top-down map");
    render->add_option("--scenario", o->scenario, help)->capture_default_str();
    render->add_option("--out", o->out, "Output folder")->required();
    render->add_option("--seconds", o->seconds, "Simulated seconds")
        ->check(CLI::Range(0.1, 3600.0))
        ->capture_default_str();
    render->add_option("--every", o->every, "Save every Nth frame as PNG")
        ->check(CLI::Range(1, 100000))
        ->capture_default_str();
    render->callback([o] { exit_code() = run_render(o->scenario, o->out, o->seconds, o->every); });

    auto* teacher = sim->add_subcommand("teacher", "Run the teacher alone and report its metrics");
    teacher->add_option("--scenario", o->scenario, help)->capture_default_str();
    teacher->add_option("--seconds", o->seconds, "Simulated seconds")
        ->check(CLI::Range(0.1, 36000.0))
        ->capture_default_str();
    teacher->add_flag("--json", o->json, "One JSON object on stdout");
    teacher->callback([o] { exit_code() = run_teacher(o->scenario, o->seconds, o->json); });
}

}  // namespace solar::cli
