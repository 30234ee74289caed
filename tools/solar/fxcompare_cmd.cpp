// `solar fxcompare --scenario F | --log LOG`: the float and the fixed-point steering learner side
// by side on the same inputs. With a scenario the car drives host_sim with its float learner;
// with a log its recorded frames are replayed. On every new view two shadow learners of the drive
// configuration, one float and one q16_16 (features and learner alike), take the same lessons and
// predict the same view, and their decoded steering, strongest mode and votes are compared. With
// a scenario the firmware built with the fixed learner (solar-drive-fixed) then drives it too.
// Instructions per call come from callgrind on a few of the same frames.
#include "fxcompare_cmd.hpp"

#include <fmt/format.h>

#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "channels_cmd.hpp"
#include "drive/host_sim/session.hpp"
#include "fx_kernel.hpp"
#include "log_reader.hpp"
#include "machine.hpp"

namespace solar::cli {
namespace {

using namespace fx;  // the learners, their codes and the frames file (fx_kernel.hpp)

// Static storage, as on the car.
drive::Brain g_brain;
FloatFeatures g_float_features;
FixedFeatures g_fixed_features;
FloatLearner g_float;
FixedLearner g_fixed;

bool reset_learners() {
    return fx::reset_learners(g_float, g_fixed);
}

double percentile(std::vector<double> v, double p) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    const auto i = static_cast<std::size_t>(std::ceil(p / 100 * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, i == 0 ? 0 : i - 1)];
}

double now_ns() {
    return static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::steady_clock::now().time_since_epoch())
                                   .count());
}

struct Compare {
    double spacing = static_cast<double>(cfg::kSteerHi - cfg::kSteerLo) / (cfg::kSteerChannels - 2);
    std::vector<double> diff_spacings;
    std::size_t views = 0, compared = 0, agree = 0, lessons = 0, only_float = 0, only_fixed = 0;
    std::size_t features_failed = 0;
    double corr_sum = 0, code_diff_max = 0;
    double ns_features_float = 0, ns_features_fixed = 0, ns_update_float = 0, ns_update_fixed = 0,
           ns_predict_float = 0, ns_predict_fixed = 0;
    std::size_t keep = 0;  // lesson frames to keep for callgrind
    std::vector<KeptFrame> kept;

    void observe(const features::ImageView& img, int roi_top_row, bool lesson, float stick_steer) {
        double t = now_ns();
        const bool okf = g_float_features.compute(img, roi_top_row);
        ns_features_float += now_ns() - t;
        t = now_ns();
        const bool okq = g_fixed_features.compute(img, roi_top_row);
        ns_features_fixed += now_ns() - t;
        if (!okf || !okq) {
            ++features_failed;
            return;
        }
        ++views;
        code_diff_max = std::max(code_diff_max, code_difference());
        const float target = std::clamp(stick_steer, -1.f, 1.f);
        if (lesson && kept.size() < keep) {
            KeptFrame k{img.width, img.height, img.channels, roi_top_row, target, {}};
            for (int y = 0; y < img.height; ++y) {
                const std::uint8_t* row =
                    img.data + static_cast<std::ptrdiff_t>(y) * img.stride_bytes;
                k.pixels.insert(k.pixels.end(), row, row + img.width * img.channels);
            }
            kept.push_back(std::move(k));
        }
        FloatLearner::Output pf;
        FixedLearner::Output pq;
        t = now_ns();
        const bool pred_f = g_float.predict(g_float_features.input, pf);
        ns_predict_float += now_ns() - t;
        t = now_ns();
        const bool pred_q = g_fixed.predict(g_fixed_features.input, pq);
        ns_predict_fixed += now_ns() - t;
        if (pred_f && pred_q) compare(pf, pq);
        if (lesson) {
            const auto uf =
                learn::output_from<float, cfg::kSteerChannels>(kFloatEnc.encode(target));
            const auto uq =
                learn::output_from<Fixed, cfg::kSteerChannels>(kFixedEnc.encode(Fixed{target}));
            t = now_ns();
            g_float.update(g_float_features.input, uf);
            ns_update_float += now_ns() - t;
            t = now_ns();
            g_fixed.update(g_fixed_features.input, uq);
            ns_update_fixed += now_ns() - t;
            ++lessons;
        }
    }

private:
    // The largest difference of one channel weight between the two feature codes.
    static double code_difference() {
        std::vector<double> a(cfg::kInputs, 0.0);
        const auto& f = g_float_features.input;
        const auto& q = g_fixed_features.input;
        for (int e = 0; e < f.count; ++e)
            a[static_cast<std::size_t>(f.index[static_cast<std::size_t>(e)])] =
                static_cast<double>(f.value[static_cast<std::size_t>(e)]);
        double m = 0;
        for (int e = 0; e < q.count; ++e) {
            const auto i = static_cast<std::size_t>(q.index[static_cast<std::size_t>(e)]);
            m = std::max(
                m, std::abs(a[i] - static_cast<double>(q.value[static_cast<std::size_t>(e)])));
            a[i] = 0;  // seen
        }
        for (const double v : a) m = std::max(m, std::abs(v));  // in the float code only
        return m;
    }

    void compare(const FloatLearner::Output& pf, const FixedLearner::Output& pq) {
        const auto mf = channels::decode_local<cfg::kModes>(kFloatEnc.layout(), pf);
        const auto mq = channels::decode_local<cfg::kModes>(kFixedEnc.layout(), pq);
        if (mf.empty() || mq.empty()) {
            only_float += mf.empty() ? 0u : 1u;
            only_fixed += mq.empty() ? 0u : 1u;
            return;
        }
        ++compared;
        const double d = std::abs(static_cast<double>(mf.strongest().value) -
                                  static_cast<double>(mq.strongest().value)) /
                         spacing;
        diff_spacings.push_back(d);
        agree += d < 0.5 ? 1u : 0u;
        // Pearson correlation of the two vote vectors (the fixed one is block floating point:
        // scaled by a power of two, which correlation ignores).
        double sf = 0, sq = 0, sff = 0, sqq = 0, sfq = 0;
        for (int k = 0; k < cfg::kSteerChannels; ++k) {
            const double a = static_cast<double>(pf(k)), b = static_cast<double>(pq(k));
            sf += a, sq += b, sff += a * a, sqq += b * b, sfq += a * b;
        }
        const double n = cfg::kSteerChannels;
        const double cov = sfq - sf * sq / n, vf = sff - sf * sf / n, vq = sqq - sq * sq / n;
        corr_sum += vf > 0 && vq > 0 ? cov / std::sqrt(vf * vq) : 1.0;
    }
};

// ---- Instruction counts: solar-fx-kernel (fx_kernel_main.cpp) under callgrind ----------

std::string run_capture(const std::string& cmd, int& rc) {
    FILE* p = popen(cmd.c_str(), "r");
    std::string text;
    if (!p) {
        rc = -1;
        return text;
    }
    std::array<char, 4096> buf{};
    std::size_t n = 0;
    while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) text.append(buf.data(), n);
    rc = pclose(p);
    return text;
}

std::filesystem::path self_dir() {
    std::error_code ec;
    return std::filesystem::read_symlink("/proc/self/exe", ec).parent_path();
}

// A path or argument as one shell word ('...' with any ' in it closed, escaped and reopened).
std::string quoted(const std::string& s) {
    std::string q = "'";
    for (const char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

// Instructions per call (x86-64 or whatever this machine is, as callgrind counts them) of the
// six measured functions over `frames`, on learners that start empty (a session's first
// lessons); without them, `error` says why.
nlohmann::json count_instructions(const std::vector<KeptFrame>& frames, const std::string& dir) {
    nlohmann::json j = {{"frames", frames.size()}};
    const auto fail = [&](const std::string& why) {
        j["error"] = why;
        return j;
    };
    if (frames.empty()) return fail("no lesson frames to count on");
    int rc = 0;
    run_capture("valgrind --version >/dev/null 2>&1", rc);
    if (rc != 0) return fail("valgrind is not installed (apt-get install valgrind)");
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    const std::string frames_path = dir + "/frames.bin", out_path = dir + "/callgrind.out";
    if (ec || !write_kernel_frames(frames_path, frames)) return fail("cannot write " + frames_path);
    const std::string exe = (self_dir() / "solar-fx-kernel").string();
    run_capture(fmt::format("valgrind --tool=callgrind --callgrind-out-file={} {} "
                            "{} >/dev/null 2>{}",
                            quoted(out_path), quoted(exe), quoted(frames_path),
                            quoted(dir + "/valgrind.log")),
                rc);
    if (!WIFEXITED(rc) || WEXITSTATUS(rc) != 0)
        return fail("callgrind failed (see " + dir + "/valgrind.log)");
    const std::string annotated = run_capture(
        fmt::format("callgrind_annotate --inclusive=yes --threshold=100 --auto=no {} 2>&1",
                    quoted(out_path)),
        rc);
    // Lines as "  12,345,678 (12.34%)  file:solar_fx_update_fixed [binary]" (a clone of the
    // function would add a suffix such as .constprop.0). --threshold=100 lists every function,
    // however small its share of the program's total (a large frame's features can leave the
    // learners' calls under the default's 1 %). (Read by hand: GCC 12's std::regex does not
    // compile warning-free under the sanitizers.)
    std::istringstream in(annotated);
    std::string l;
    constexpr std::string_view kMark = ":solar_fx_";
    while (std::getline(in, l)) {
        const std::size_t first = l.find_first_not_of(' ');
        const std::size_t at = l.find(kMark);
        if (first == std::string::npos || at == std::string::npos ||
            l.find("=>") != std::string::npos)
            continue;
        std::string digits;
        std::size_t p = first;
        for (; p < l.size() && (std::isdigit(static_cast<unsigned char>(l[p])) || l[p] == ','); ++p)
            if (l[p] != ',') digits += l[p];
        if (digits.empty() || p >= l.size() || l[p] != ' ') continue;
        std::size_t end = at + kMark.size();
        while (end < l.size() &&
               (std::islower(static_cast<unsigned char>(l[end])) || l[end] == '_'))
            ++end;
        const std::string name = l.substr(at + kMark.size(), end - at - kMark.size());
        if (end < l.size() && l[end] != '.' && l[end] != ' ') continue;  // another symbol
        // A function inlining other files' code is listed once per file; the line with its
        // whole inclusive cost is the largest.
        const double per_call = std::stod(digits) / static_cast<double>(frames.size());
        if (!j.contains(name) || j[name].get<double>() < per_call) j[name] = per_call;
    }
    for (const char* k : {"features_float", "features_fixed", "predict_float", "predict_fixed",
                          "update_float", "update_fixed"})
        if (!j.contains(k)) return fail(std::string("callgrind_annotate shows no solar_fx_") + k);
    return j;
}

// ---- The fixed learner driving -------------------------------------------------------------

// The same firmware built with the fixed learner (solar-drive-fixed, next to this program) on
// the same scenario and seed; its scenario's report, or nothing if it did not run.
std::optional<nlohmann::json> run_fixed_drive(const std::string& scenario, const std::string& out,
                                              std::optional<unsigned> seed, int laps,
                                              double teach_s) {
    const auto exe = self_dir() / "solar-drive-fixed";
    if (!std::filesystem::exists(exe)) return std::nullopt;
    std::string cmd =
        fmt::format("{} --scenario {} --out {} --laps {} --teach-s {} --json", quoted(exe.string()),
                    quoted(scenario), quoted(out), laps, teach_s);
    if (seed) cmd += fmt::format(" --seed {}", *seed);
    cmd += " 2>/dev/null";
    int rc = 0;
    const std::string text = run_capture(cmd, rc);
    // 0: every threshold met, 3: a threshold missed (the report is still whole).
    if (!WIFEXITED(rc) || (WEXITSTATUS(rc) != 0 && WEXITSTATUS(rc) != 3)) return std::nullopt;
    const auto j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.contains("scenarios") || j["scenarios"].empty()) return std::nullopt;
    return j["scenarios"].begin().value();
}

// ---- The report ----------------------------------------------------------------------------

struct Source {
    std::string name;  // the scenario or the log
    bool closed_loop = false;
    std::optional<drive::host_sim::SessionResult> float_drive;  // the float car (scenario)
    std::optional<nlohmann::json> fixed_drive;  // solar-drive-fixed's report (scenario)
};

nlohmann::json number_or_null(const nlohmann::json& j, const char* key) {
    return j.contains(key) && j[key].is_number() ? j[key] : nlohmann::json(nullptr);
}

int report(const Compare& c, const Source& src, const nlohmann::json& instr, const std::string& out,
           bool json_out) {
    const double n_views = std::max<double>(1, static_cast<double>(c.views));
    const double n_lessons = std::max<double>(1, static_cast<double>(c.lessons));
    const auto& fd = src.fixed_drive;
    const nlohmann::json null(nullptr);
    nlohmann::json j = {
        {src.closed_loop ? "scenario" : "log", src.name},
        {"machine", cpu_name()},
        {"views", c.views},
        {"frames_compared", c.compared},
        {"lessons", c.lessons},
        {"features_failed", c.features_failed},
        {"feature_code_diff_max", c.code_diff_max},
        {"mode_agreement",
         c.compared ? static_cast<double>(c.agree) / static_cast<double>(c.compared) : 0.0},
        {"steer_diff_mean_spacings",
         c.compared ? std::accumulate(c.diff_spacings.begin(), c.diff_spacings.end(), 0.0) /
                          static_cast<double>(c.compared)
                    : 0.0},
        {"steer_diff_p99_spacings", percentile(c.diff_spacings, 99)},
        {"steer_diff_max_spacings", percentile(c.diff_spacings, 100)},
        {"evidence_correlation", c.compared ? c.corr_sum / static_cast<double>(c.compared) : 0.0},
        {"frames_only_float_decoded", c.only_float},
        {"frames_only_fixed_decoded", c.only_fixed},
        {"autonomy_float_pct",
         src.float_drive ? nlohmann::json(src.float_drive->autonomy_pct) : null},
        {"autonomy_fixed_pct", fd ? number_or_null(*fd, "autonomy_pct") : null},
        {"offset_float_m",
         src.float_drive ? nlohmann::json(src.float_drive->mean_abs_offset_m) : null},
        {"offset_fixed_m", fd ? number_or_null(*fd, "mean_abs_offset_m") : null},
        {"interventions_float",
         src.float_drive ? nlohmann::json(src.float_drive->interventions) : null},
        {"interventions_fixed", fd ? number_or_null(*fd, "interventions") : null},
        {"linkage_bytes_float", FloatLearner::kLinkageBytes},
        {"linkage_bytes_fixed", FixedLearner::kLinkageBytes},
        {"features_us_float", c.ns_features_float / n_views / 1e3},
        {"features_us_fixed", c.ns_features_fixed / n_views / 1e3},
        {"update_us_float", c.ns_update_float / n_lessons / 1e3},
        {"update_us_fixed", c.ns_update_fixed / n_lessons / 1e3},
        {"predict_us_float", c.ns_predict_float / n_views / 1e3},
        {"predict_us_fixed", c.ns_predict_fixed / n_views / 1e3},
        {"instructions", instr},
    };
    std::ofstream(out + "/report.json") << j.dump(2) << "\n";

    const auto instr_cell = [&](const char* k) {
        return instr.contains(k) ? fmt::format("{:.0f}", instr[k].get<double>()) : std::string("—");
    };
    std::string driving;
    if (!src.closed_loop) {
        driving = "| driving | a log: no closed loop | |\n";
    } else {
        const auto& r = *src.float_drive;
        driving = fmt::format(
            "| driving: autonomy (%), interventions, mean offset (m) | {:.1f}, {}, {:.3f} | {} |\n",
            r.autonomy_pct, r.interventions, r.mean_abs_offset_m,
            fd ? fmt::format("{:.1f}, {}, {:.3f}", fd->value("autonomy_pct", 0.0),
                             fd->value("interventions", -1), fd->value("mean_abs_offset_m", 0.0))
               : std::string("solar-drive-fixed did not run"));
    }
    const std::string md = fmt::format(
        "# Fixed point against float: {}\n\n{} Two shadow learners of the drive configuration "
        "(float; q16_16 features and learner with uq2_14 linkage) took the same {} lessons and "
        "predicted the same {} views. Machine: {}.\n\n"
        "| figure | float | fixed |\n|---|---|---|\n"
        "| strongest mode agrees with float's | | {:.4f} |\n"
        "| decoded steering difference, mean / p99 / max (channel spacings) | | {:.4f} / {:.4f} "
        "/ {:.4f} |\n"
        "| correlation of the votes | | {:.5f} |\n"
        "| largest difference of a feature channel weight | | {:.2e} |\n"
        "| linkage (bytes) | {} | {} |\n"
        "| features, update, predict (µs, this machine, same run) | {:.1f}, {:.1f}, {:.1f} | "
        "{:.1f}, {:.1f}, {:.1f} |\n"
        "| features, update, predict (instructions per call, callgrind, {} frames) | {}, {}, {} | "
        "{}, {}, {} |\n"
        "{}{}",
        src.name,
        src.closed_loop ? "The car drove the scenario with its float learner."
                        : "The log's frames were replayed.",
        c.lessons, c.compared, cpu_name(), j["mode_agreement"].get<double>(),
        j["steer_diff_mean_spacings"].get<double>(), j["steer_diff_p99_spacings"].get<double>(),
        j["steer_diff_max_spacings"].get<double>(), j["evidence_correlation"].get<double>(),
        c.code_diff_max, FloatLearner::kLinkageBytes, FixedLearner::kLinkageBytes,
        j["features_us_float"].get<double>(), j["update_us_float"].get<double>(),
        j["predict_us_float"].get<double>(), j["features_us_fixed"].get<double>(),
        j["update_us_fixed"].get<double>(), j["predict_us_fixed"].get<double>(),
        instr.value("frames", 0), instr_cell("features_float"), instr_cell("update_float"),
        instr_cell("predict_float"), instr_cell("features_fixed"), instr_cell("update_fixed"),
        instr_cell("predict_fixed"), driving,
        instr.contains("error")
            ? "\nInstruction counts: " + instr["error"].get<std::string>() + "\n"
            : std::string());
    std::ofstream(out + "/report.md") << md;
    std::cout << (json_out ? j.dump() + "\n" : md);
    return 0;
}

struct Opts {
    std::string scenario = "loop", log, out = "out/fxcompare";
    std::optional<unsigned> seed;
    int laps = 10, callgrind_frames = 16;
    double teach_s = 60;
    bool json = false;
};

int run_fxcompare(const Opts& o) {
    if (!reset_learners()) {
        std::cerr << "solar fxcompare: the drive's parameters do not fit a learner\n";
        return 2;
    }
    std::error_code ec;
    std::filesystem::create_directories(o.out, ec);
    if (ec) {
        std::cerr << "solar fxcompare: cannot create " << o.out << ": " << ec.message() << "\n";
        return 2;
    }
    auto cmp = std::make_unique<Compare>();
    cmp->keep = static_cast<std::size_t>(o.callgrind_frames);
    Source src;
    if (!o.log.empty()) {
        DriveLogInfo info;
        std::string error;
        const auto step = [&](const features::ImageView* frame, const drive::log::StepEntry& s) {
            if (frame) cmp->observe(*frame, info.roi_top_row, (s.flags & 1) != 0, s.stick_steer);
        };
        if (!walk_drive_log(o.log, !o.json, step, info, error)) {
            std::cerr << "solar fxcompare: " << error << "\n";
            return 2;
        }
        src.name = info.stem;
    } else {
        drive::host_sim::SessionOptions so;
        so.scenario = o.scenario;
        so.laps = o.laps;
        so.teach_s = o.teach_s;
        so.storage_dir = o.out + "/storage";
        so.trace = false;
        if (o.seed) so.seed = *o.seed;
        std::size_t steps = 0;
        const auto hook = [&](drive::host_sim::Devices&, drive::host_sim::Loop& loop,
                              const drive::StepRecord& r) {
            ++steps;
            if (!o.json && steps % 300 == 0)
                std::cerr << fmt::format("\r  step {}", steps) << std::flush;
            if (!r.have_frame || !(r.predicted || r.lesson) || !loop.frame()) return;
            cmp->observe(drive::host_sim::Loop::view(*loop.frame()), loop.settings().roi_top_row,
                         r.lesson, r.stick_steer);
        };
        src.float_drive = drive::host_sim::run_session(so, g_brain, hook);
        if (!o.json) std::cerr << "\n";
        if (!src.float_drive->error.empty()) {
            std::cerr << "solar fxcompare: " << src.float_drive->error << "\n";
            return 2;
        }
        src.name = o.scenario;
        src.closed_loop = true;
        if (!o.json) std::cerr << "  the fixed learner driving (solar-drive-fixed) ...\n";
        src.fixed_drive =
            run_fixed_drive(o.scenario, o.out + "/fixed_drive", o.seed, o.laps, o.teach_s);
    }
    nlohmann::json instr = {{"frames", 0}, {"error", "--callgrind-frames 0"}};
    if (o.callgrind_frames > 0) {
        if (!o.json) std::cerr << "  instruction counts (callgrind) ...\n";
        instr = count_instructions(cmp->kept, o.out + "/callgrind");
    }
    return report(*cmp, src, instr, o.out, o.json);
}

}  // namespace

void add_fxcompare_command(CLI::App& app) {
    auto o = std::make_shared<Opts>();
    auto* c = app.add_subcommand(
        "fxcompare",
        "The float and the fixed-point steering learner side by side on a scenario or a log");
    auto* scenario = c->add_option("--scenario", o->scenario,
                                   "A bundled scenario's name or a JSON path (closed loop)")
                         ->capture_default_str();
    c->add_option("--log", o->log, "A drive log (NAME, NAME.slog or NAME.sidx) instead")
        ->excludes(scenario);
    c->add_option("--out", o->out, "Report folder (report.json, report.md)")->capture_default_str();
    c->add_option("--seed", o->seed, "World seed (default: the scenario's)");
    c->add_option("--laps", o->laps, "Autonomous laps")
        ->check(CLI::Range(1, 1000))
        ->capture_default_str();
    c->add_option("--teach-s", o->teach_s, "Seconds of teaching")
        ->check(CLI::Range(1.0, 3600.0))
        ->capture_default_str();
    c->add_option("--callgrind-frames", o->callgrind_frames,
                  "Lesson frames to count instructions on under callgrind (0: none)")
        ->check(CLI::Range(0, 1000))
        ->capture_default_str();
    c->add_flag("--json", o->json, "Print report.json on stdout instead of the table");
    c->callback([o] { exit_code() = run_fxcompare(*o); });
}

}  // namespace solar::cli
