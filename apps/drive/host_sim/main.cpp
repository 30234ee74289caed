// solar-drive for host_sim: the road follower on the simulated car. Runs the standard
// scenarios (teach, then autonomous laps with the person as safety driver) and writes the
// report (report.md, report.json, PNGs) with a one-screen summary.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <sys/utsname.h>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <thread>
#include <vector>

#include "plot/plot.hpp"
#include "session.hpp"

namespace {

using nlohmann::json;
namespace dh = solar::drive::host_sim;
namespace drive = solar::drive;

// The whole learner, in static storage as on the car (not on the stack, not in the heap).
drive::Brain g_brain;

struct Thresholds {
    double autonomy_pct = 99, offset_share = 0.15, fork_share = 0.99, follow_pct = 90,
           lighting_autonomy_pct = 95;
};

std::string machine() {
    std::string cpu = "unknown CPU";
    std::ifstream info("/proc/cpuinfo");
    for (std::string line; std::getline(info, line);)
        if (line.rfind("model name", 0) == 0) {
            cpu = line.substr(line.find(':') + 2);
            break;
        }
    utsname u{};
    uname(&u);
    return fmt::format("{} x {}, {} {}", std::thread::hardware_concurrency(), cpu, u.sysname,
                       u.machine);
}

// The thresholds a scenario is held to. The shipped five by name: the acceptance list of issue
// [4] (item 9). A suite track by its kind: the acceptance list of issue [6]. Any: it must not
// have stood in failsafe, and must have driven its laps.
std::vector<std::pair<std::string, bool>> checks(const dh::SessionResult& r, const Thresholds& t,
                                                 const std::string& kind, int laps) {
    std::vector<std::pair<std::string, bool>> c;
    const auto road = [&](double autonomy_pct) {
        c.emplace_back(fmt::format("autonomy >= {:.0f} %", autonomy_pct),
                       r.autonomy_pct >= autonomy_pct);
        c.emplace_back(fmt::format("mean abs offset <= {:.0f} % of width", t.offset_share * 100),
                       r.mean_abs_offset_m <= t.offset_share * r.road_width_m);
    };
    if (kind == "road" || kind == "lighting") {
        road(99);
    } else if (kind == "texture") {
        road(95);
    } else if (kind == "split") {
        c.emplace_back("branch as commanded in every passage",
                       r.fork_passages > 0 && r.fork_correct == r.fork_passages);
        c.emplace_back("never between the branches (0 s off-road)", r.offroad_s == 0);
        c.emplace_back("no intervention (merges included)", r.interventions == 0);
    } else if (kind == "obstacle") {
        c.emplace_back("no collision", r.collisions == 0);
        c.emplace_back("autonomy >= 95 %", r.autonomy_pct >= 95);
    } else if (kind == "person") {
        c.emplace_back("in band >= 95 %", r.follow_in_band_pct >= 95);
    } else if (r.follows) {
        c.emplace_back(fmt::format("in band >= {:.0f} %", t.follow_pct),
                       r.follow_in_band_pct >= t.follow_pct);
    } else if (r.scenario == "fork") {
        c.emplace_back(fmt::format("branch as commanded >= {:.0f} %", t.fork_share * 100),
                       r.fork_passages > 0 && r.fork_correct >= t.fork_share * r.fork_passages);
        c.emplace_back("never between the branches (0 s off-road)", r.offroad_s == 0);
    } else if (r.scenario == "obstacle") {
        c.emplace_back("no collision", r.collisions == 0);
    } else if (r.scenario == "lighting") {
        c.emplace_back(fmt::format("autonomy >= {:.0f} %", t.lighting_autonomy_pct),
                       r.autonomy_pct >= t.lighting_autonomy_pct);
    } else {
        road(t.autonomy_pct);
    }
    c.emplace_back("never stood in failsafe", r.failsafe_steps == 0);
    if (!r.follows) c.emplace_back(fmt::format("{} laps driven", laps), r.laps >= laps);
    return c;
}

json to_json(const dh::SessionResult& r, const Thresholds& t, const std::string& kind, int laps) {
    json j = {{"autonomy_pct", r.autonomy_pct},
              {"interventions", r.interventions},
              {"mean_abs_offset_m", r.mean_abs_offset_m},
              {"road_width_m", r.road_width_m},
              {"offroad_s", r.offroad_s},
              {"collisions", r.collisions},
              {"laps", r.laps},
              {"teach_s", r.teach_s},
              {"autonomous_s", r.auto_s},
              {"lessons", r.lessons},
              {"model_saves", r.saves},
              {"needs_supervision_pct", r.supervision_flag_pct},
              {"takeovers", r.takeovers},
              {"flag_recall_pct", r.flag_recall_pct},
              {"self_reinforcements", r.counters.self_reinforcements},
              {"match_p10_p50_p90", r.match_pct},
              {"coherence_p10_p50_p90", r.coherence_pct},
              // The safety model's counters (apps/drive/README.md, "Safety model").
              {"safety",
               {{"model_file", std::string(to_string(r.boot.steer.state))},
                {"may_save", r.boot.may_save},
                {"regressions_loaded", r.boot.regression_loaded},
                {"familiarity_loaded", r.boot.familiarity_loaded},
                {"divergence_power_adopted", r.boot.power_adopted},
                {"learning_rates_adopted", r.boot.rates_adopted},
                {"failsafe_steps", r.failsafe_steps},
                {"saves_blocked", r.counters.saves_blocked},
                {"save_failures", r.counters.save_failures},
                {"servo_write_failures", r.counters.servo_write_failures},
                {"late_camera_waits", r.counters.late_camera_waits},
                {"can_rx_frames", r.counters.can_rx_frames}}}};
    if (r.fork_passages > 0) {
        j["fork_passages"] = r.fork_passages;
        j["fork_correct"] = r.fork_correct;
    }
    if (r.follows) j["follow_in_band_pct"] = r.follow_in_band_pct;
    if (r.follows && r.follow_start_box.w > 0) {  // followed by the tracked box
        j["follow_box_steered_pct"] = r.follow_box_steered_pct;
        j["follow_box_iou_mean"] = r.follow_box_iou_mean;
        j["follow_lost_s"] = r.follow_lost_s;
    }
    if (r.obstacle_passages > 0) {
        j["obstacle_passages"] = r.obstacle_passages;
        j["obstacle_own_passages"] = r.obstacle_own_passages;
    }
    json c = json::object();
    for (const auto& [what, ok] : checks(r, t, kind, laps)) c[what] = ok;
    j["thresholds_met"] = c;
    return j;
}

// Steering over time: what went to the servo, the person's stick, and the learner's modes
// (the chosen one apart from the others).
cv::Mat steering_plot(const dh::SessionResult& r) {
    namespace plot = solar::plot;
    plot::Series out{"steering output", {}, {}, false, 0, false};
    plot::Series stick{"person's stick (when driving)", {}, {}, false, 0, true};
    plot::Series chosen{"chosen mode", {}, {}, false, 0, true};
    plot::Series other{"other modes", {}, {}, false, 0, true};
    for (std::size_t i = 0; i < r.trace.size(); i += 2) {
        const dh::TracePoint& p = r.trace[i];
        out.x.push_back(p.t_s), out.y.push_back(p.out_steer);
        if (p.mode == drive::Mode::kTeach || p.mode == drive::Mode::kOverride)
            stick.x.push_back(p.t_s), stick.y.push_back(p.stick_steer);
        for (int m = 0; m < p.n_modes; ++m) {
            plot::Series& s = m == p.chosen ? chosen : other;
            s.x.push_back(p.t_s), s.y.push_back(p.mode_steer[static_cast<std::size_t>(m)]);
        }
    }
    plot::Panel panel{r.scenario + ": steering over time (teach until " +
                          fmt::format("{:.0f}", r.teach_s) + " s, then autonomous)",
                      "time (s)",
                      "steering (-1..1, left positive)",
                      {other, chosen, stick, out},
                      -1.05,
                      1.05};
    return plot::render({panel}, 1400, 460);
}

// The per-step trace as CSV (every frame: pose, mode, steering, the modes, self-assessment).
bool write_trace_csv(const std::string& path, const dh::SessionResult& r) {
    std::ofstream f(path);
    f << "t_s,x_m,y_m,mode,out_steer,stick_steer,n_modes,chosen";
    for (int m = 0; m < drive::config::kModes; ++m) f << ",mode" << m << "_steer";
    for (int m = 0; m < drive::config::kModes; ++m) f << ",mode" << m << "_evidence";
    f << ",needs_supervision,match,coherence,evidence,match_flag,match_lost,coherence_flag\n";
    for (const dh::TracePoint& p : r.trace) {
        f << fmt::format("{:.3f},{:.3f},{:.3f},{},{:.4f},{:.4f},{},{}", p.t_s, p.pose.x_m,
                         p.pose.y_m, drive::to_string(p.mode), p.out_steer, p.stick_steer,
                         p.n_modes, p.chosen);
        for (const float v : p.mode_steer) f << fmt::format(",{:.4f}", v);
        for (const float v : p.mode_evidence) f << fmt::format(",{:.4g}", v);
        f << fmt::format(",{},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f}\n",
                         p.needs_supervision ? 1 : 0, p.match, p.coherence, p.evidence,
                         p.match_flag, p.match_lost, p.coherence_flag);
    }
    return static_cast<bool>(f);
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{
        "solar-drive (host_sim): teach the simulated car, then let it drive; writes a report"};
    std::vector<std::string> scenarios{"loop", "fork", "obstacle", "lighting", "person"};
    std::string out = "out/drive";
    dh::SessionOptions so;
    double person_s = 180;
    bool json_out = false;
    app.add_option("--scenario", scenarios, "Scenarios to run (names or JSON paths)")
        ->capture_default_str();
    app.add_option("--out", out, "Report folder (report.md, report.json, PNGs, models)")
        ->capture_default_str();
    app.add_option("--teach-s", so.teach_s, "Seconds of teaching before the hand-over")
        ->capture_default_str()
        ->check(CLI::Range(1.0, 3600.0));
    app.add_option("--laps", so.laps, "Autonomous laps per scenario")
        ->capture_default_str()
        ->check(CLI::Range(1, 1000));
    app.add_option("--follow-s", person_s, "Autonomous seconds for person following")
        ->capture_default_str()
        ->check(CLI::Range(1.0, 3600.0));
    app.add_option("--route", so.route,
                   "The navigator's branches at successive forks, cycled, e.g. left,right "
                   "(default: the plan the person drove by while teaching)")
        ->delimiter(',')
        ->check(CLI::IsMember({"left", "straight", "right"}));
    unsigned long long seed = 0;
    CLI::Option* seed_opt =
        app.add_option("--seed", seed, "Seed of every scenario's world (default: each its own)");
    int seeds = 1;
    app.add_option("--seeds", seeds,
                   "Repeat each scenario with N world seeds: its own, then 1 .. N-1")
        ->check(CLI::Range(1, 100))
        ->excludes(seed_opt);
    bool suite = false;
    app.add_flag(
        "--suite", suite,
        "Run the suite of tracks in boards/host_sim/scenarios/suite (with any --scenario)");
    bool no_priors = false;
    app.add_flag("--no-route-priors", no_priors, "The navigator sends no route priors");
    bool record = false;
    app.add_flag("--record", record,
                 "Write a drive log per scenario (SCENARIO/drive.slog + .sidx; ~19 KB per frame)");
    app.add_option("--self-reinforce", so.self_reinforce_rate,
                   "Learn from the car's own confident steering at this rate (0: off)")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 0.5));
    app.add_flag("--follow-tracker", so.follow_tracker,
                 "Person following (person scenarios; others ignore it) steers by the person's "
                 "tracked box (core/track) where it is trusted, started on the box where the "
                 "person stands when teaching begins");
    app.add_flag("--json", json_out, "Print report.json on stdout instead of the summary");
    const CLI::Option* scenario_opt = app.get_option("--scenario");
    CLI11_PARSE(app, argc, argv);
    so.route_priors = !no_priors;
    if (*seed_opt) so.seed = seed;
    if (suite) {
        if (!*scenario_opt) scenarios.clear();
        std::vector<std::string> tracks;
        const std::string suite_dir = solar::host_sim::scenario_dir() + "/suite";
        std::error_code dir_ec;
        for (const auto& e : std::filesystem::directory_iterator(suite_dir, dir_ec))
            if (e.path().extension() == ".json") tracks.push_back(e.path().string());
        if (dir_ec || tracks.empty()) {
            std::cerr << "solar-drive: no suite tracks in " << suite_dir << "\n";
            return 2;
        }
        std::sort(tracks.begin(), tracks.end());
        scenarios.insert(scenarios.end(), tracks.begin(), tracks.end());
    }

    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec) {
        std::cerr << "solar-drive: cannot create " << out << ": " << ec.message() << "\n";
        return 2;
    }
    const Thresholds th;
    json report = {{"machine", machine()},
                   {"teach_s", so.teach_s},
                   {"laps", so.laps},
                   {"learner_bytes", sizeof(drive::Brain)},
                   {"scenarios", json::object()}};
    std::vector<dh::SessionResult> results;
    bool all_met = true;
    std::vector<std::string> kinds, rows;
    for (const std::string& name : scenarios) {
        std::string error;
        const auto sc =
            solar::host_sim::load_scenario(solar::host_sim::resolve_scenario(name), error);
        if (!sc) {
            std::cerr << "solar-drive: " << error << "\n";
            return 2;
        }
        for (int k = 0; k < seeds; ++k) {
            dh::SessionOptions o = so;
            o.scenario = name;
            if (k > 0) o.seed = static_cast<unsigned long long>(k);
            const unsigned long long world_seed = o.seed ? *o.seed : sc->seed;
            const std::string row =
                seeds > 1 ? fmt::format("{} (seed {})", sc->name, world_seed) : sc->name;
            const std::string dir =
                out + "/" + sc->name +
                (seeds > 1 ? fmt::format("-seed{}", world_seed) : std::string());
            o.storage_dir = dir + "/storage";
            std::filesystem::create_directories(o.storage_dir, ec);
            if (record) o.record = dir + "/drive";
            if (!json_out) std::cerr << fmt::format("solar-drive: {} ...\n", row);
            // Person following has no laps: it runs for a fixed time.
            if (sc->teacher.mode == solar::host_sim::TeacherSpec::Mode::kFollow)
                o.auto_s = person_s;
            dh::SessionResult r = dh::run_session(o, g_brain);
            if (!r.error.empty()) {
                std::cerr << "solar-drive: " << name << ": " << r.error << "\n";
                return 2;
            }
            if (!r.boot.may_save)
                std::cerr << "solar-drive: " << name << ": the model file in " << o.storage_dir
                          << " could not be read or put aside: nothing was saved over it\n";
            if (!solar::plot::write_png(dir + "/path.png", r.map) ||
                !solar::plot::write_png(dir + "/steering.png", steering_plot(r)) ||
                !solar::plot::write_png(
                    dir + "/linkage.png",
                    solar::plot::heat_map(
                        r.linkage,
                        fmt::format("steering linkage: {} channels (rows) x {} inputs (columns)",
                                    r.linkage.rows, r.linkage.cols),
                        1600, 300)) ||
                !write_trace_csv(dir + "/trace.csv", r))
                return 2;
            json j = to_json(r, th, sc->kind, so.laps);
            if (seeds > 1) j["seed"] = world_seed;
            if (!sc->kind.empty()) j["kind"] = sc->kind;
            report["scenarios"][row] = j;
            for (const auto& [what, ok] : checks(r, th, sc->kind, so.laps)) all_met = all_met && ok;
            results.push_back(std::move(r));
            kinds.push_back(sc->kind);
            rows.push_back(row);
        }
    }
    report["all_thresholds_met"] = all_met;
    std::ofstream(out + "/report.json") << report.dump(2) << "\n";

    // report.md and the summary: the same table.
    std::string table =
        "| scenario | autonomy % | interventions | mean abs offset m (of width) | off-road s | "
        "collisions | laps | forks as commanded | in band % | flag before take-overs | flag up "
        "% | thresholds |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (std::size_t i = 0; i < results.size(); ++i) {
        const dh::SessionResult& r = results[i];
        std::string verdict;
        for (const auto& [what, ok] : checks(r, th, kinds[i], so.laps))
            verdict += (verdict.empty() ? "" : "; ") + what + (ok ? " ✓" : " ✗");
        table += fmt::format(
            "| {} | {:.1f} | {} | {} | {:.2f} | {} | {} | {} | {} | {} | {:.0f} | {} |\n", rows[i],
            r.autonomy_pct, r.interventions,
            r.follows ? std::string("-")
                      : fmt::format("{:.3f} ({:.0f} %)", r.mean_abs_offset_m,
                                    100 * r.mean_abs_offset_m / r.road_width_m),
            r.offroad_s, r.collisions, r.follows ? std::string("-") : std::to_string(r.laps),
            r.fork_passages ? fmt::format("{}/{}", r.fork_correct, r.fork_passages) : "-",
            r.follows ? fmt::format("{:.1f}", r.follow_in_band_pct) : "-",
            r.takeovers ? fmt::format("{:.0f} % of {}", r.flag_recall_pct, r.takeovers) : "-",
            r.supervision_flag_pct, verdict);
    }
    std::ofstream md(out + "/report.md");
    md << "# solar-drive on host_sim\n\n"
       << fmt::format(
              "Teach {:.0f} s (the person drives), then {} autonomous laps with the "
              "person as safety driver (person following: {:.0f} s). Measured over the "
              "autonomous part; \"flag up %\" is of the steps the car drove itself. Machine: "
              "{}.\n\n",
              so.teach_s, so.laps, person_s, report["machine"].get<std::string>())
       << table << "\nPer scenario: `path.png` (top-down, coloured by mode), `steering.png` "
       << "(steering over time with the chosen mode), `linkage.png` (the steering linkage), "
          "`trace.csv` (every step: pose, mode, "
       << "steering, the decoded modes and their evidence, match, coherence and their "
          "thresholds).\n";
    if (json_out) {
        std::cout << report.dump() << "\n";
    } else {
        std::cout << table << fmt::format("\nReport: {}/report.md (and report.json, PNGs)\n", out);
    }
    return all_met ? 0 : 3;
}
