// `solar channels encode|decode|bias|demo`: the channel representation from the command line.
#include "channels_cmd.hpp"

#include <fmt/format.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "../plot/plot.hpp"
#include "channel_dispatch.hpp"
#include "channel_lines.hpp"

namespace solar::cli {
namespace {

namespace ch = solar::channels;
using nlohmann::json;

std::vector<int> channel_list() {
    std::vector<int> v;
    [&]<int... Ns>(std::integer_sequence<int, Ns...>) {
        (v.push_back(Ns), ...);
    }
    (SupportedChannels{});
    return v;
}

// Reads stdin line by line, skipping blanks and '#' comments; returns how many lines failed.
template <class F>
int for_each_input_line(F&& f) {
    std::string line;
    int number = 0, failed = 0;
    while (std::getline(std::cin, line)) {
        ++number;
        const std::string t = trim(line);
        if (t.empty() || t[0] == '#') continue;
        std::string error;
        if (!f(t, error)) {
            ++failed;
            std::cerr << "line " << number << ": " << error << "\n";
            std::cout << refusal_line(number, error) << "\n";
        }
    }
    return failed;
}

ch::Readout readout_from_name(const std::string& name, const std::string& basis) {
    for (const ch::Readout r : ch::kAllReadouts)
        if (ch::to_string(r) == name) return r;
    return basis == "bspline" ? ch::Readout::kBSplinePrefilterMoment : ch::Readout::kLocal;
}

void add_layout_options(CLI::App& cmd, LayoutOptions& o) {
    cmd.add_option("--basis", o.basis, "Channel basis")
        ->check(CLI::IsMember({"cos2", "bspline", "gaussian"}))
        ->capture_default_str();
    cmd.add_option("--layout", o.layout, "Channel layout")
        ->check(CLI::IsMember({"linear", "modular", "log"}))
        ->capture_default_str();
    const std::vector<int> ns = channel_list();
    cmd.add_option("--channels,-n", o.channels, "Number of channels N")
        ->check(CLI::IsMember(ns))
        ->capture_default_str();
    cmd.add_option("--lo", o.lo, "Lower end of the range (modular: first channel centre)")
        ->capture_default_str();
    cmd.add_option("--hi", o.hi, "Upper end of the range (not used by modular with --period)")
        ->capture_default_str();
    cmd.add_option("--period", o.period, "Period of a modular layout (default: hi - lo)");
    cmd.add_option("--offset", o.offset, "Log layout: channels are linear in log(x + offset)")
        ->capture_default_str();
    cmd.add_option("--sigma", o.sigma, "Gaussian basis width in channel spacings")
        ->check(CLI::Range(0.05, 5.0))
        ->capture_default_str();
    cmd.add_flag("--reject-out-of-range", o.reject_out_of_range,
                 "Encode out-of-range values as empty codes instead of clamping them");
}

// Refuses a layout that core would mark invalid, with the reason.
bool check_layout(const LayoutOptions& o) {
    bool ok = true;
    with_encoder(o, [&](const auto& enc) { ok = enc.layout().valid(); });
    if (!ok) {
        std::cerr << "solar channels: invalid layout: ";
        if (o.layout == "modular")
            std::cerr << "the period must be finite and > 0\n";
        else if (o.layout == "log")
            std::cerr << "need finite lo < hi and lo + offset > 0\n";
        else
            std::cerr << "need finite lo < hi\n";
    }
    return ok;
}

int run_encode(const LayoutOptions& o, bool dense) {
    if (!check_layout(o)) return 2;
    int failed = 0;
    with_encoder(o, [&](const auto& enc) {
        failed = for_each_input_line([&](const std::string& line, std::string& error) {
            json out;
            if (!encode_line(enc, line, dense, out, error)) return false;
            std::cout << out.dump() << "\n";
            return true;
        });
    });
    return failed == 0 ? 0 : 1;
}

int run_decode(const LayoutOptions& o, int modes, const std::string& decoder, bool from_values) {
    if (!check_layout(o)) return 2;
    const ch::Readout readout = readout_from_name(decoder, o.basis);
    int failed = 0;
    with_encoder(o, [&](const auto& enc) {
        failed = for_each_input_line([&](const std::string& line, std::string& error) {
            json out;
            if (!decode_line(enc, readout, line, from_values, modes, out, error)) return false;
            std::cout << out.dump() << "\n";
            return true;
        });
    });
    return failed == 0 ? 0 : 1;
}

struct BiasOptions {
    std::string out;
    int channels = 15;
    double lo = -1, hi = 1;
    int points = 2001;
    double noise = 0.02;
    int repeats = 100;
    unsigned seed = 1;
    bool json = false;
};

struct Pair {
    std::string basis;
    ch::Readout readout;
    [[nodiscard]] std::string label() const {
        return basis + " / " + std::string(ch::to_string(readout));
    }
};

const std::vector<Pair> kPairs = {
    {"cos2", ch::Readout::kLocal},
    {"cos2", ch::Readout::kMaximumLikelihood},
    {"cos2", ch::Readout::kPopulation},
    {"bspline", ch::Readout::kBSplinePeak},
    {"bspline", ch::Readout::kBSplinePrefilterPeak},
    {"bspline", ch::Readout::kBSplinePrefilterMoment},
    {"bspline", ch::Readout::kPopulation},
    {"gaussian", ch::Readout::kLocal},
    {"gaussian", ch::Readout::kMaximumLikelihood},
    {"gaussian", ch::Readout::kPopulation},
};

struct Curve {
    std::vector<double> x, clean, noisy, rmse;
    double max_clean = 0, max_noisy = 0, mean_rmse = 0;
};

Curve bias_curve(const BiasOptions& b, const Pair& p) {
    LayoutOptions o;
    o.basis = p.basis;
    o.channels = b.channels;
    o.lo = b.lo;
    o.hi = b.hi;
    Curve curve;
    with_encoder(o, [&](const auto& enc) {
        using Enc = std::decay_t<decltype(enc)>;
        std::mt19937_64 rng(b.seed);
        std::normal_distribution<double> noise(0.0, b.noise);
        const double spacing = enc.layout().spacing_at(b.lo);
        for (int i = 0; i < b.points; ++i) {
            const double x = i + 1 == b.points
                                 ? b.hi
                                 : b.lo + (b.hi - b.lo) * i / static_cast<double>(b.points - 1);
            const double clean = ch::bias_in_spacings(p.readout, enc, x);
            double sum = 0, sq = 0;
            int decoded = 0;
            for (int r = 0; r < b.repeats; ++r) {
                ch::Dense<double, Enc::kChannels> c = enc.encode_dense(x);
                for (int k = 0; k < Enc::kChannels; ++k) c(k) += noise(rng);
                const auto m = ch::decode_with<1>(p.readout, enc, c);
                if (m.empty()) continue;
                const double e = (m.strongest().value - x) / spacing;
                sum += e;
                sq += e * e;
                ++decoded;
            }
            const double noisy = decoded ? sum / decoded : std::nan("");
            const double rmse = decoded ? std::sqrt(sq / decoded) : std::nan("");
            curve.x.push_back(x);
            curve.clean.push_back(clean);
            curve.noisy.push_back(noisy);
            curve.rmse.push_back(rmse);
            curve.max_clean = std::max(curve.max_clean, std::abs(clean));
            curve.max_noisy = std::max(curve.max_noisy, std::abs(noisy));
            curve.mean_rmse += rmse / b.points;
        }
    });
    return curve;
}

int run_bias(const BiasOptions& b) {
    std::error_code ec;
    std::filesystem::create_directories(b.out, ec);
    if (ec) {
        std::cerr << "solar channels bias: cannot create " << b.out << ": " << ec.message() << "\n";
        return 2;
    }
    std::vector<Curve> curves;
    for (const Pair& p : kPairs) curves.push_back(bias_curve(b, p));

    const std::string csv_path = b.out + "/bias.csv";
    std::ofstream csv(csv_path);
    csv << "basis,decoder,x,bias_spacings,noisy_bias_spacings,noisy_rmse_spacings\n";
    for (std::size_t i = 0; i < kPairs.size(); ++i)
        for (std::size_t k = 0; k < curves[i].x.size(); ++k)
            csv << fmt::format("{},{},{:.9g},{:.6e},{:.6e},{:.6e}\n", kPairs[i].basis,
                               ch::to_string(kPairs[i].readout), curves[i].x[k], curves[i].clean[k],
                               curves[i].noisy[k], curves[i].rmse[k]);
    csv.close();
    if (!csv) {
        std::cerr << "solar channels bias: cannot write " << csv_path << "\n";
        return 2;
    }

    // One row per basis: clean codes left, noisy codes right.
    std::vector<plot::Panel> panels;
    for (const std::string basis : {"cos2", "bspline", "gaussian"}) {
        plot::Panel clean{fmt::format("{}: bias of clean codes ({} channels on [{}, {}])", basis,
                                      b.channels, b.lo, b.hi),
                          "encoded value x",
                          "bias (channel spacings)",
                          {}};
        plot::Panel noisy{fmt::format("{}: mean bias, channel noise sigma {} ({} draws)", basis,
                                      b.noise, b.repeats),
                          "encoded value x",
                          "bias (channel spacings)",
                          {}};
        for (std::size_t i = 0; i < kPairs.size(); ++i) {
            if (kPairs[i].basis != basis) continue;
            const std::string name(ch::to_string(kPairs[i].readout));
            clean.series.push_back({name, curves[i].x, curves[i].clean});
            noisy.series.push_back({name, curves[i].x, curves[i].noisy});
        }
        panels.push_back(std::move(clean));
        panels.push_back(std::move(noisy));
    }
    if (!plot::write_png(b.out + "/bias.png", plot::render(panels, 820, 360, 2))) return 2;

    json figures = json::object();
    if (!b.json) {
        fmt::print(
            "Largest |decode(encode(x)) - x| over [{}, {}], {} channels, in channel "
            "spacings:\n",
            b.lo, b.hi, b.channels);
        fmt::print("  {:<34} {:>12} {:>14} {:>14}\n", "basis / decoder", "clean", "noisy mean",
                   "noisy rmse");
    }
    for (std::size_t i = 0; i < kPairs.size(); ++i) {
        figures[kPairs[i].label()] = {{"max_abs_bias_spacings", curves[i].max_clean},
                                      {"max_abs_noisy_bias_spacings", curves[i].max_noisy},
                                      {"mean_noisy_rmse_spacings", curves[i].mean_rmse}};
        if (!b.json)
            fmt::print("  {:<34} {:>12.3e} {:>14.3e} {:>14.3e}\n", kPairs[i].label(),
                       curves[i].max_clean, curves[i].max_noisy, curves[i].mean_rmse);
    }
    if (b.json) {
        std::cout << json{{"channels", b.channels},
                          {"lo", b.lo},
                          {"hi", b.hi},
                          {"noise", b.noise},
                          {"repeats", b.repeats},
                          {"pairs", figures},
                          {"csv", csv_path},
                          {"png", b.out + "/bias.png"}}
                         .dump()
                  << "\n";
    } else {
        fmt::print("Wrote {} and {}/bias.png\n", csv_path, b.out);
    }
    return 0;
}

// A bimodal steering example: two groups of demonstrations, decoded as two modes.
int run_demo(const std::string& out_dir, unsigned seed) {
    std::error_code ec;
    std::filesystem::create_directories(out_dir, ec);
    if (ec) {
        std::cerr << "solar channels demo: cannot create " << out_dir << ": " << ec.message()
                  << "\n";
        return 2;
    }
    constexpr int n = 15;
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<double, n>> enc({-1.0, 1.0});
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> left(-0.5, 0.03), right(0.45, 0.03);
    ch::Dense<double, n> c = ch::Dense<double, n>::Zero();
    for (int i = 0; i < 30; ++i) ch::accumulate(c, enc.encode(left(rng)));
    for (int i = 0; i < 20; ++i) ch::accumulate(c, enc.encode(right(rng)));
    const auto modes = ch::decode_local<3>(enc.layout(), c);
    const auto mean = ch::decode_population(enc, c);

    plot::Series bars{"channel value", {}, {}, true};
    for (int k = 0; k < n; ++k) {
        bars.x.push_back(enc.layout().value(k));
        bars.y.push_back(c(k));
    }
    plot::Series found{"decoded modes (evidence)", {}, {}, true, 0.04};
    for (const auto& m : modes) {
        found.x.push_back(m.value);
        found.y.push_back(m.evidence);
    }
    plot::Series avg{
        "population vector (the average)", {mean.strongest().value}, {25.0}, true, 0.04};
    std::vector<plot::Panel> panels = {
        {"50 steering demonstrations, channel coded (15 cos2 channels)",
         "steering (channel centres)",
         "channel value",
         {bars}},
        {"Local decoding keeps the two modes apart; the average lies between them",
         "steering",
         "evidence (samples)",
         {found, avg}}};
    for (auto& p : panels) p.x_lo = -1.05, p.x_hi = 1.05;
    const std::string png = out_dir + "/demo.png";
    if (!plot::write_png(png, plot::render(panels, 1000, 380))) return 2;

    fmt::print(
        "Channel demo: 30 samples near -0.5 and 20 near +0.45, 15 cos2 channels on [-1, 1]\n");
    for (int i = 0; i < modes.count; ++i)
        fmt::print("  mode {}: steering {:+.4f}  evidence {:5.2f} samples  coherence {:.3f}\n",
                   i + 1, modes[i].value, modes[i].evidence, modes[i].coherence);
    fmt::print("  population vector (average): {:+.4f}, a value no demonstration took\n",
               mean.strongest().value);
    fmt::print("Wrote {}\n", png);
    return 0;
}

}  // namespace

int& exit_code() {
    static int code = 0;
    return code;
}

void add_channels_command(CLI::App& app) {
    auto* channels = app.add_subcommand("channels", "Channel representation: encode, decode, bias");
    channels->require_subcommand(1);

    auto layout = std::make_shared<LayoutOptions>();
    auto dense = std::make_shared<bool>(false);
    auto* encode = channels->add_subcommand(
        "encode", "Encode values (one per line on stdin) into channel codes, one JSON per line");
    add_layout_options(*encode, *layout);
    encode->add_flag("--dense", *dense, "Also print the dense channel vector");
    encode->callback([layout, dense] { exit_code() = run_encode(*layout, *dense); });

    auto dlayout = std::make_shared<LayoutOptions>();
    auto modes = std::make_shared<int>(3);
    auto decoder = std::make_shared<std::string>();
    auto from_values = std::make_shared<bool>(false);
    auto* decode = channels->add_subcommand(
        "decode",
        "Decode channel vectors (one per line on stdin: N numbers, or an `encode` JSON line) "
        "into modes, one JSON per line");
    add_layout_options(*decode, *dlayout);
    decode->add_option("--modes,-k", *modes, "Report at most K modes")
        ->check(CLI::Range(1, kMaxModes))
        ->capture_default_str();
    std::vector<std::string> names;
    for (const ch::Readout r : ch::kAllReadouts) names.emplace_back(ch::to_string(r));
    decode
        ->add_option("--decoder", *decoder,
                     "Decoder (default: local; bspline-prefilter for --basis bspline)")
        ->check(CLI::IsMember(names));
    decode->add_flag("--from-values", *from_values,
                     "Each line holds values to encode and sum, then decode");
    decode->callback([dlayout, modes, decoder, from_values] {
        exit_code() = run_decode(*dlayout, *modes, *decoder, *from_values);
    });

    auto bias = std::make_shared<BiasOptions>();
    auto* bias_cmd = channels->add_subcommand(
        "bias", "decode(encode(x)) - x over the range for every basis/decoder pair (CSV + PNG)");
    bias_cmd->add_option("--out", bias->out, "Folder for bias.csv and bias.png")->required();
    bias_cmd->add_option("--channels,-n", bias->channels, "Number of channels")
        ->check(CLI::IsMember(channel_list()))
        ->check(CLI::Range(5, 64))
        ->capture_default_str();
    bias_cmd->add_option("--lo", bias->lo, "Lower end of the range")->capture_default_str();
    bias_cmd->add_option("--hi", bias->hi, "Upper end of the range")->capture_default_str();
    bias_cmd->add_option("--points", bias->points, "Values over the range")
        ->check(CLI::Range(2, 1000000))
        ->capture_default_str();
    bias_cmd->add_option("--noise", bias->noise, "Std. dev. of noise added to every channel")
        ->check(CLI::Range(0.0, 1.0))
        ->capture_default_str();
    bias_cmd->add_option("--repeats", bias->repeats, "Noise draws per value")
        ->check(CLI::Range(1, 100000))
        ->capture_default_str();
    bias_cmd->add_option("--seed", bias->seed, "Seed of the noise")->capture_default_str();
    bias_cmd->add_flag("--json", bias->json, "Print the figures as one JSON object");
    bias_cmd->callback([bias] {
        if (!(bias->lo < bias->hi) || !std::isfinite(bias->hi - bias->lo)) {
            std::cerr << "solar channels bias: need finite --lo < --hi\n";
            exit_code() = 2;
            return;
        }
        exit_code() = run_bias(*bias);
    });

    auto demo_out = std::make_shared<std::string>();
    auto demo_seed = std::make_shared<unsigned>(1);
    auto* demo = channels->add_subcommand(
        "demo", "Encode a bimodal set of steering samples, decode its modes, plot both");
    demo->add_option("--out", *demo_out, "Folder for demo.png")->required();
    demo->add_option("--seed", *demo_seed, "Seed of the samples")->capture_default_str();
    demo->callback([demo_out, demo_seed] { exit_code() = run_demo(*demo_out, *demo_seed); });
}

}  // namespace solar::cli
