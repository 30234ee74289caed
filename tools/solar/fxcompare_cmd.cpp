// `solar fxcompare --scenario F`: the float and the fixed-point steering learner side by side on
// the same inputs. The car drives a host_sim scenario with its float learner; on every step two
// shadow learners of the drive configuration, one float and one q16_16, take the same lessons
// and predict the same view, and their decoded steering, strongest mode and votes are compared.
// Then the firmware built with the fixed learner (solar-drive-fixed) drives the same scenario.
#include "fxcompare_cmd.hpp"

#include <fmt/format.h>

#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include "channels_cmd.hpp"
#include "drive/host_sim/session.hpp"

namespace solar::cli {
namespace {

namespace cfg = solar::drive::config;
using Fixed = num::q16_16;
using FloatLearner = learn::QHebb<cfg::kInputs, cfg::kSteerChannels, float>;
using FixedLearner = learn::QHebb<cfg::kInputs, cfg::kSteerChannels, Fixed>;
using FixedInput = learn::SparseInput<Fixed, cfg::kInputs, cfg::Features::Input::kCapacity>;

// Static storage, as on the car.
drive::Brain g_brain;
FloatLearner g_float;
FixedLearner g_fixed;
FixedInput g_fixed_input;

// The drive's steering parameters; fixed point folds the lazy scale back below 1/128 instead of
// 1e-12 (fits_fixed: q16_16 must hold 1/s).
learn::Params fixed_params() {
    learn::Params p = cfg::learner_params();
    p.renormalise_below = 1.0 / 128;
    return p;
}

std::string cpu_name() {
    std::ifstream f("/proc/cpuinfo");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
    return "unknown CPU";
}

double percentile(std::vector<double> v, double p) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    const auto i = static_cast<std::size_t>(std::ceil(p / 100 * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, i == 0 ? 0 : i - 1)];
}

struct Compare {
    channels::Encoder<channels::Cos2Basis, cfg::SteerLayout> float_enc{
        cfg::SteerLayout{cfg::kSteerLo, cfg::kSteerHi}};
    using FixedLayout = channels::LinearLayout<Fixed, cfg::kSteerChannels>;
    channels::Encoder<channels::Cos2Basis, FixedLayout> fixed_enc{FixedLayout{
        Fixed{static_cast<double>(cfg::kSteerLo)}, Fixed{static_cast<double>(cfg::kSteerHi)}}};
    double spacing = static_cast<double>(cfg::kSteerHi - cfg::kSteerLo) / (cfg::kSteerChannels - 2);
    std::vector<double> diff_spacings;
    std::size_t compared = 0, agree = 0, lessons = 0, only_float = 0, only_fixed = 0;
    double corr_sum = 0;
    double ns_update_float = 0, ns_update_fixed = 0, ns_predict_float = 0, ns_predict_fixed = 0;

    static double now_ns() {
        return static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                       std::chrono::steady_clock::now().time_since_epoch())
                                       .count());
    }

    void observe(const cfg::Features::Input& in, bool lesson, float stick_steer) {
        g_fixed_input.clear();
        for (int e = 0; e < in.count; ++e)
            g_fixed_input.push(in.index[static_cast<std::size_t>(e)],
                               Fixed{static_cast<double>(in.value[static_cast<std::size_t>(e)])});
        g_fixed_input.valid = g_fixed_input.valid && in.valid;
        if (lesson) {
            const float target = std::clamp(stick_steer, -1.f, 1.f);
            const auto uf =
                learn::output_from<float, cfg::kSteerChannels>(float_enc.encode(target));
            const auto uq = learn::output_from<Fixed, cfg::kSteerChannels>(
                fixed_enc.encode(Fixed{static_cast<double>(target)}));
            double t = now_ns();
            g_float.update(in, uf);
            ns_update_float += now_ns() - t;
            t = now_ns();
            g_fixed.update(g_fixed_input, uq);
            ns_update_fixed += now_ns() - t;
            ++lessons;
        }
        FloatLearner::Output pf;
        FixedLearner::Output pq;
        double t = now_ns();
        const bool okf = g_float.predict(in, pf);
        ns_predict_float += now_ns() - t;
        t = now_ns();
        const bool okq = g_fixed.predict(g_fixed_input, pq);
        ns_predict_fixed += now_ns() - t;
        if (!okf || !okq) return;
        const auto mf = channels::decode_local<cfg::kModes>(float_enc.layout(), pf);
        const auto mq = channels::decode_local<cfg::kModes>(fixed_enc.layout(), pq);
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

// The fixed learner driving: the same firmware built with it (solar-drive-fixed, next to this
// program) on the same scenario and seed; its scenario's report, or nothing if it did not run.
std::optional<nlohmann::json> run_fixed_drive(const std::string& scenario, const std::string& out,
                                              std::optional<unsigned> seed, int laps,
                                              double teach_s) {
    std::error_code ec;
    const auto exe =
        std::filesystem::read_symlink("/proc/self/exe", ec).parent_path() / "solar-drive-fixed";
    if (ec || !std::filesystem::exists(exe)) return std::nullopt;
    std::string cmd = fmt::format("'{}' --scenario '{}' --out '{}' --laps {} --teach-s {} --json",
                                  exe.string(), scenario, out, laps, teach_s);
    if (seed) cmd += fmt::format(" --seed {}", *seed);
    cmd += " 2>/dev/null";
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) return std::nullopt;
    std::string text;
    std::array<char, 4096> buf{};
    std::size_t n = 0;
    while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) text.append(buf.data(), n);
    const int rc = pclose(p);
    // 0: every threshold met, 3: a threshold missed (the report is still whole).
    if (!WIFEXITED(rc) || (WEXITSTATUS(rc) != 0 && WEXITSTATUS(rc) != 3)) return std::nullopt;
    const auto j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.contains("scenarios") || j["scenarios"].empty()) return std::nullopt;
    return j["scenarios"].begin().value();
}

int run_fxcompare(const std::string& scenario, const std::string& out, std::optional<unsigned> seed,
                  int laps, double teach_s, bool json_out) {
    if (!g_float.reset(cfg::learner_params()) || !g_fixed.reset(fixed_params())) {
        std::cerr << "solar fxcompare: the drive's parameters do not fit a learner\n";
        return 2;
    }
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec) {
        std::cerr << "solar fxcompare: cannot create " << out << ": " << ec.message() << "\n";
        return 2;
    }
    auto cmp = std::make_unique<Compare>();
    drive::host_sim::SessionOptions o;
    o.scenario = scenario;
    o.laps = laps;
    o.teach_s = teach_s;
    o.storage_dir = out + "/storage";
    o.trace = false;
    if (seed) o.seed = *seed;
    std::size_t steps = 0;
    const auto hook = [&](drive::host_sim::Devices&, drive::host_sim::Loop&,
                          const drive::StepRecord& r) {
        ++steps;
        if (!json_out && steps % 300 == 0)
            std::cerr << fmt::format("\r  step {}", steps) << std::flush;
        if (!r.have_frame || !(r.predicted || r.lesson)) return;  // no new view this step
        cmp->observe(g_brain.features.input, r.lesson, r.stick_steer);
    };
    const drive::host_sim::SessionResult res = drive::host_sim::run_session(o, g_brain, hook);
    if (!json_out) std::cerr << "\n";
    if (!res.error.empty()) {
        std::cerr << "solar fxcompare: " << res.error << "\n";
        return 2;
    }
    const Compare& c = *cmp;
    if (!json_out) std::cerr << "  the fixed learner driving (solar-drive-fixed) ...\n";
    const auto fixed = run_fixed_drive(scenario, out + "/fixed_drive", seed, laps, teach_s);
    const double n_lessons = std::max<double>(1, static_cast<double>(c.lessons));
    const double n_pred = static_cast<double>(c.compared + c.only_float + c.only_fixed);
    nlohmann::json j = {
        {"scenario", scenario},
        {"machine", cpu_name()},
        {"frames_compared", c.compared},
        {"lessons", c.lessons},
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
        {"autonomy_float_pct", res.autonomy_pct},
        {"autonomy_fixed_pct", fixed ? (*fixed)["autonomy_pct"] : nlohmann::json(nullptr)},
        {"offset_float_m", res.mean_abs_offset_m},
        {"offset_fixed_m", fixed ? (*fixed)["mean_abs_offset_m"] : nlohmann::json(nullptr)},
        {"interventions_float", res.interventions},
        {"interventions_fixed", fixed ? (*fixed)["interventions"] : nlohmann::json(nullptr)},
        {"linkage_bytes_float", FloatLearner::kLinkageBytes},
        {"linkage_bytes_fixed", FixedLearner::kLinkageBytes},
        {"update_us_float", c.ns_update_float / n_lessons / 1e3},
        {"update_us_fixed", c.ns_update_fixed / n_lessons / 1e3},
        {"predict_us_float", n_pred > 0 ? c.ns_predict_float / n_pred / 1e3 : 0.0},
        {"predict_us_fixed", n_pred > 0 ? c.ns_predict_fixed / n_pred / 1e3 : 0.0},
    };
    std::ofstream(out + "/report.json") << j.dump(2) << "\n";
    const std::string md = fmt::format(
        "# Fixed point against float: {}\n\nThe car drove with its float learner; two shadow "
        "learners of the drive configuration (float, q16_16 with uq2_14 linkage) took the same "
        "{} lessons and predicted the same {} views. Machine: {}.\n\n"
        "| figure | float | fixed |\n|---|---|---|\n"
        "| strongest mode agrees with float's | | {:.4f} |\n"
        "| decoded steering difference, mean / p99 / max (channel spacings) | | {:.4f} / {:.4f} "
        "/ {:.4f} |\n"
        "| correlation of the votes | | {:.5f} |\n"
        "| linkage (bytes) | {} | {} |\n"
        "| update (µs, this machine, same run) | {:.1f} | {:.1f} |\n"
        "| predict (µs) | {:.1f} | {:.1f} |\n"
        "| driving: autonomy (%), interventions, mean offset (m) | {:.1f}, {}, {:.3f} | {} |\n",
        scenario, c.lessons, c.compared, cpu_name(), j["mode_agreement"].get<double>(),
        j["steer_diff_mean_spacings"].get<double>(), j["steer_diff_p99_spacings"].get<double>(),
        j["steer_diff_max_spacings"].get<double>(), j["evidence_correlation"].get<double>(),
        FloatLearner::kLinkageBytes, FixedLearner::kLinkageBytes,
        j["update_us_float"].get<double>(), j["update_us_fixed"].get<double>(),
        j["predict_us_float"].get<double>(), j["predict_us_fixed"].get<double>(), res.autonomy_pct,
        res.interventions, res.mean_abs_offset_m,
        fixed ? fmt::format("{:.1f}, {}, {:.3f}", (*fixed)["autonomy_pct"].get<double>(),
                            (*fixed)["interventions"].get<int>(),
                            (*fixed)["mean_abs_offset_m"].get<double>())
              : std::string("solar-drive-fixed did not run"));
    std::ofstream(out + "/report.md") << md;
    std::cout << (json_out ? j.dump() + "\n" : md);
    return 0;
}

}  // namespace

void add_fxcompare_command(CLI::App& app) {
    struct Opts {
        std::string scenario = "loop", out = "out/fxcompare";
        std::optional<unsigned> seed;
        int laps = 10;
        double teach_s = 60;
        bool json = false;
    };
    auto o = std::make_shared<Opts>();
    auto* c = app.add_subcommand(
        "fxcompare", "The float and the fixed-point steering learner side by side on a scenario");
    c->add_option("--scenario", o->scenario, "A bundled scenario's name or a JSON path")
        ->capture_default_str();
    c->add_option("--out", o->out, "Report folder (report.json, report.md)")->capture_default_str();
    c->add_option("--seed", o->seed, "World seed (default: the scenario's)");
    c->add_option("--laps", o->laps, "Autonomous laps")
        ->check(CLI::Range(1, 1000))
        ->capture_default_str();
    c->add_option("--teach-s", o->teach_s, "Seconds of teaching")
        ->check(CLI::Range(1.0, 3600.0))
        ->capture_default_str();
    c->add_flag("--json", o->json, "Print report.json on stdout instead of the table");
    c->callback([o] {
        exit_code() = run_fxcompare(o->scenario, o->out, o->seed, o->laps, o->teach_s, o->json);
    });
}

}  // namespace solar::cli
