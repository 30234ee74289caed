// Fuzz target: the text `solar channels encode|decode` read on stdin (tools/solar/
// channel_lines.hpp), one line at a time, against three layouts and every readout. The first
// byte picks the layout, the channel count, the readout and the options. Properties: a line is
// answered or refused with a message, never both; an answer is JSON that serialises; decoded
// modes are at most the ones asked for.
#include <cstdint>
#include <sstream>
#include <string>

#include "fuzz_check.hpp"
#include "solar/any_basis.hpp"
#include "solar/channel_lines.hpp"

namespace {

namespace ch = solar::channels;
using solar::cli::AnyBasis;

template <class Enc>
void run_lines(const Enc& enc, std::uint8_t pick, const std::string& text) {
    const ch::Readout readout =
        ch::kAllReadouts[static_cast<std::size_t>(pick >> 4) % ch::kAllReadouts.size()];
    const bool dense = pick & 1, from_values = pick & 2;
    const int modes = 1 + (pick >> 2) % solar::cli::kMaxModes;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
        const std::string t = solar::cli::trim(line);
        if (t.empty() || t[0] == '#') continue;
        for (const bool decode : {false, true}) {
            nlohmann::json out;
            std::string error;
            const bool ok =
                decode ? solar::cli::decode_line(enc, readout, t, from_values, modes, out, error)
                       : solar::cli::encode_line(enc, t, dense, out, error);
            SOLAR_FUZZ_REQUIRE(ok == error.empty(), "answered, or refused with a message");
            if (!ok) {
                (void)solar::cli::refusal_line(1, error);  // what the CLI prints for it
                continue;
            }
            (void)out.dump();  // NaN and infinities become null: never a throw
            if (decode)
                SOLAR_FUZZ_REQUIRE(out.at("modes").size() <= static_cast<std::size_t>(modes),
                                   "no more modes than asked for");
        }
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 2) return 0;
    const std::uint8_t layout = data[0], pick = data[1];
    const std::string text(reinterpret_cast<const char*>(data + 2), size - 2);
    AnyBasis basis;
    basis.kind = static_cast<AnyBasis::Kind>(layout % 3);
    const auto policy = (layout & 4) ? ch::OutOfRange::kReject : ch::OutOfRange::kClamp;
    switch ((layout >> 3) % 6) {
        case 0:
            run_lines(ch::Encoder<AnyBasis, ch::LinearLayout<double, 15>>({-1, 1}, basis, policy),
                      pick, text);
            break;
        case 1:
            run_lines(ch::Encoder<AnyBasis, ch::LinearLayout<double, 3>>({0, 1}, basis, policy),
                      pick, text);
            break;
        case 2:
            run_lines(ch::Encoder<AnyBasis, ch::ModularLayout<double, 8>>({0, 6.283185307179586},
                                                                          basis, policy),
                      pick, text);
            break;
        case 3:
            run_lines(ch::Encoder<AnyBasis, ch::ModularLayout<double, 3>>({-1, 2}, basis, policy),
                      pick, text);
            break;
        case 4:
            run_lines(ch::Encoder<AnyBasis, ch::LogLayout<double, 12>>({1, 1000, 0}, basis, policy),
                      pick, text);
            break;
        default:
            run_lines(ch::Encoder<AnyBasis, ch::LogLayout<double, 4>>({0, 10, 0.5}, basis, policy),
                      pick, text);
            break;
    }
    return 0;
}
