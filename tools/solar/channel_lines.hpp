// One line of `solar channels encode|decode` input to its JSON answer: the CLI's text parsing,
// shared with its fuzz target (tests/fuzz). Errors are messages, never exceptions.
#pragma once

#include <fmt/format.h>

#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <solar/channels/channels.hpp>
#include <sstream>
#include <string>
#include <vector>

namespace solar::cli {

inline constexpr int kMaxModes = 16;

inline std::string trim(const std::string& s) {
    const auto b = s.find_first_not_of(" \t\r");
    if (b == std::string::npos) return {};
    return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

// Parses a whole token as a double ("nan", "inf" included); false if anything is left over.
inline bool parse_double(const std::string& token, double& out) {
    if (token.empty()) return false;
    char* end = nullptr;
    out = std::strtod(token.c_str(), &end);
    return end == token.c_str() + token.size();
}

// Splits on whitespace and commas, parsing each piece as a number.
inline bool parse_numbers(const std::string& line, std::vector<double>& out, std::string& bad) {
    out.clear();
    std::string token;
    std::istringstream in(line);
    std::string piece;
    while (in >> piece) {
        std::stringstream parts(piece);
        while (std::getline(parts, token, ',')) {
            if (token.empty()) continue;
            double v = 0;
            if (!parse_double(token, v)) {
                bad = token;
                return false;
            }
            out.push_back(v);
        }
    }
    return true;
}

inline nlohmann::json modes_json(const auto& modes, int limit) {
    using nlohmann::json;
    namespace ch = solar::channels;
    json list = json::array();
    for (int i = 0; i < modes.count && i < limit; ++i)
        list.push_back({{"value", modes[i].value},
                        {"evidence", modes[i].evidence},
                        {"coherence", modes[i].coherence}});
    return {{"status", std::string(ch::to_string(modes.status))}, {"modes", list}};
}

// A channel vector from a line: N numbers, or an `encode` JSON object (dense or sparse).
template <class Enc>
bool vector_from_line(const Enc& enc, const std::string& line, bool from_values,
                      solar::channels::Dense<double, Enc::kChannels>& c, std::string& error) {
    namespace ch = solar::channels;
    using nlohmann::json;
    constexpr int n = Enc::kChannels;
    c.setZero();
    std::vector<double> values;
    if (line[0] == '{') {
        json j;
        try {
            j = json::parse(line);
            if (j.contains("dense")) {
                values = j.at("dense").get<std::vector<double>>();
            } else {
                const int first = j.at("first").get<int>();
                const auto w = j.at("weights").get<std::vector<double>>();
                if (first < 0 || first >= n || w.size() != 3) {
                    error = "sparse code does not fit " + std::to_string(n) + " channels";
                    return false;
                }
                for (int k = 0; k < 3; ++k) c((first + k) % n) += w[static_cast<std::size_t>(k)];
                return true;
            }
        } catch (const json::exception& e) {
            error = std::string("bad JSON: ") + e.what();
            return false;
        }
    } else {
        std::string bad;
        if (!parse_numbers(line, values, bad)) {
            error = "not a number: '" + bad + "'";
            return false;
        }
    }
    if (from_values) {
        for (const double x : values) ch::accumulate(c, enc.encode(x));
        return true;
    }
    if (values.size() != static_cast<std::size_t>(n)) {
        error = fmt::format("expected {} channel values, got {}", n, values.size());
        return false;
    }
    for (int k = 0; k < n; ++k) c(k) = values[static_cast<std::size_t>(k)];
    return true;
}

// The JSON line a refused input line gets on stdout (its message goes to stderr as well). The
// message quotes the line, which need not be UTF-8: bytes that are not become U+FFFD (JSON
// cannot carry them; dump() would throw).
inline std::string refusal_line(int number, const std::string& error) {
    return nlohmann::json{{"line", number}, {"error", error}}.dump(
        -1, ' ', false, nlohmann::json::error_handler_t::replace);
}

// `encode`: one number per line; false with `error` when the line is not one.
template <class Enc>
bool encode_line(const Enc& enc, const std::string& line, bool dense, nlohmann::json& out,
                 std::string& error) {
    namespace ch = solar::channels;
    double x = 0;
    if (!parse_double(line, x)) {
        error = "not a number: '" + line + "'";
        return false;
    }
    const auto code = enc.encode(x);
    out = {{"value", x},
           {"status", std::string(ch::to_string(code.status))},
           {"first", code.first},
           {"weights", code.weight}};
    if (dense) {
        const auto d = ch::to_dense(code);
        out["dense"] = std::vector<double>(d.data(), d.data() + d.size());
    }
    return true;
}

// `decode`: a channel vector (or values to encode and add, `from_values`) to at most `modes`
// modes by `readout`.
template <class Enc>
bool decode_line(const Enc& enc, solar::channels::Readout readout, const std::string& line,
                 bool from_values, int modes, nlohmann::json& out, std::string& error) {
    namespace ch = solar::channels;
    ch::Dense<double, Enc::kChannels> c;
    if (!vector_from_line(enc, line, from_values, c, error)) return false;
    const auto m = ch::decode_with<kMaxModes>(readout, enc, c);
    out = modes_json(m, modes);
    out["decoder"] = std::string(ch::to_string(readout));
    return true;
}

}  // namespace solar::cli
