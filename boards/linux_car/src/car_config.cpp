// The car's TOML configuration (toml++): each known key read into CarConfig with its type and
// range checked; anything unknown, mistyped or out of range is an error naming file:line: key.
#include "solar/linux_car/car_config.hpp"

#define TOML_HEADER_ONLY 1
#define TOML_EXCEPTIONS 1
#include <toml.h>

#include <algorithm>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

namespace solar::linux_car {
namespace {

struct ConfigError {
    std::string text;
};

class Reader {
public:
    Reader(const std::string& name, CarConfig& cfg) : name_(name), cfg_(cfg) {}

    void section(const toml::table& root) {
        for (auto&& [key, node] : root) {
            const std::string k(key.str());
            const toml::table* t = node.as_table();
            if (!t) fail(node, k, "expected a [section]");
            if (k == "camera")
                camera(*t);
            else if (k == "servo")
                servo(*t);
            else if (k == "rc")
                rc(*t);
            else if (k == "can")
                keys(*t, "can",
                     {{"interface",
                       [&](const toml::node& n, const std::string& q) {
                           cfg_.can_interface = text<16>(n, q);
                       }},
                      {"heartbeat_required",
                       [&](const toml::node& n, const std::string& q) {
                           cfg_.heartbeat_required = boolean(n, q);
                       }},
                      {"heartbeat_timeout_ms", [&](const toml::node& n, const std::string& q) {
                           cfg_.heartbeat_timeout_ms = static_cast<int>(integer(n, q, 20, 250));
                       }}});
            else if (k == "storage")
                keys(*t, "storage", {{"folder", [&](const toml::node& n, const std::string& q) {
                                          cfg_.storage_folder = text<128>(n, q);
                                      }}});
            else if (k == "watchdog")
                keys(*t, "watchdog",
                     {{"device",
                       [&](const toml::node& n, const std::string& q) {
                           cfg_.watchdog_device = text<128>(n, q);
                       }},
                      {"timeout_s", [&](const toml::node& n, const std::string& q) {
                           cfg_.watchdog_timeout_s = static_cast<int>(integer(n, q, 1, 60));
                       }}});
            else if (k == "drive")
                keys(*t, "drive",
                     {{"steer_limit_rad",
                       [&](const toml::node& n, const std::string& q) {
                           cfg_.steer_limit_rad = real(n, q, 0.05, 1.5);
                       }},
                      {"max_speed_mps", [&](const toml::node& n, const std::string& q) {
                           cfg_.max_speed_mps = real(n, q, 0.1, 30);
                       }}});
            else if (k == "follow")
                keys(*t, "follow",
                     {{"tracker",
                       [&](const toml::node& n, const std::string& q) {
                           if (!follow_line_) follow_line_ = n.source().begin.line;
                           cfg_.follow_tracker = boolean(n, q);
                       }},
                      {"start_box_px",
                       [&](const toml::node& n, const std::string& q) {
                           follow_line_ = n.source().begin.line;
                           const toml::array* a = n.as_array();
                           if (!a || a->size() != 4)
                               fail(n, q, "expected [x, y, w, h] in camera pixels");
                           for (std::size_t i = 0; i < 4; ++i)
                               cfg_.follow_start_box_px[i] =
                                   static_cast<float>(real(*a->get(i), q, 0, 4096));
                       }},
                      {"lost_distance", [&](const toml::node& n, const std::string& q) {
                           cfg_.follow_lost_distance = real(n, q, 0.01, 2);
                       }}});
            else
                fail(node, k,
                     "unknown section (camera, servo, rc, can, storage, watchdog, drive, follow)");
        }
    }

private:
    using Handler = std::function<void(const toml::node&, const std::string&)>;

    [[noreturn]] void fail(const toml::node& n, const std::string& key, const std::string& what) {
        std::ostringstream s;
        s << name_ << ":" << n.source().begin.line << ": " << key << ": " << what;
        throw ConfigError{s.str()};
    }
    void keys(const toml::table& t, const std::string& section,
              const std::map<std::string, Handler>& handlers) {
        for (auto&& [key, node] : t) {
            const std::string k(key.str());
            const std::string q = section + "." + k;
            const auto h = handlers.find(k);
            if (h == handlers.end()) {
                std::string known;
                for (const auto& [name, fn] : handlers) known += (known.empty() ? "" : ", ") + name;
                fail(node, q, "unknown key (" + section + " has " + known + ")");
            }
            h->second(node, q);
        }
    }
    long long integer(const toml::node& n, const std::string& q, long long lo, long long hi) {
        const auto v = n.value_exact<std::int64_t>();
        if (!v) fail(n, q, "expected an integer");
        if (*v < lo || *v > hi)
            fail(n, q, "must be in " + std::to_string(lo) + ".." + std::to_string(hi));
        return *v;
    }
    double real(const toml::node& n, const std::string& q, double lo, double hi) {
        const auto v = n.value<double>();  // an integer is a number too
        if (!v || n.is_boolean()) fail(n, q, "expected a number");
        if (!(*v >= lo && *v <= hi)) {
            std::ostringstream s;
            s << "must be in " << lo << ".." << hi;
            fail(n, q, s.str());
        }
        return *v;
    }
    bool boolean(const toml::node& n, const std::string& q) {
        const auto v = n.value_exact<bool>();
        if (!v) fail(n, q, "expected true or false");
        return *v;
    }
    template <std::size_t N>
    Text<N> text(const toml::node& n, const std::string& q) {
        const auto v = n.value_exact<std::string>();
        if (!v) fail(n, q, "expected a string");
        if (v->size() + 1 > N) fail(n, q, "longer than " + std::to_string(N - 1) + " characters");
        return Text<N>(*v);
    }
    std::string choice(const toml::node& n, const std::string& q,
                       std::initializer_list<const char*> options) {
        const auto v = n.value_exact<std::string>();
        std::string list;
        for (const char* o : options) list += (list.empty() ? "" : ", ") + std::string(o);
        if (!v) fail(n, q, "expected one of " + list);
        for (const char* o : options)
            if (*v == o) return *v;
        fail(n, q, "'" + *v + "' is none of " + list);
    }

    // [min, centre, max] in microseconds, min < centre < max.
    hal::PulseCalibration pulses(const toml::node& n, const std::string& q) {
        const toml::array* a = n.as_array();
        if (!a || a->size() != 3) fail(n, q, "expected [min_us, centre_us, max_us]");
        hal::PulseCalibration c;
        c.min.us = static_cast<std::int32_t>(integer(*a->get(0), q, 500, 2500));
        c.centre.us = static_cast<std::int32_t>(integer(*a->get(1), q, 500, 2500));
        c.max.us = static_cast<std::int32_t>(integer(*a->get(2), q, 500, 2500));
        if (!c.valid()) fail(n, q, "needs min < centre < max");
        return c;
    }

public:
    // Rules across keys, checked once the whole file is read (reported at the later key).
    void across() {
        const ServoChannelConfig &a = cfg_.servo[0], &b = cfg_.servo[1];
        const bool same = cfg_.servo_kind == ServoKind::kSysfsPwm
                              ? a.pwm.chip == b.pwm.chip && a.pwm.channel == b.pwm.channel
                              : a.pca_channel == b.pca_channel;
        if (same)
            fail_at(std::max(steer_line_, throttle_line_),
                    throttle_line_ >= steer_line_ ? "servo.throttle" : "servo.steer",
                    throttle_line_ >= steer_line_ ? "the same output as servo.steer"
                                                  : "the same output as servo.throttle");
        if (cfg_.roi_top_row + 16 > cfg_.camera_height)
            fail_at(roi_line_, "camera.roi_top_row",
                    "leaves fewer than 16 image rows below it (camera.height " +
                        std::to_string(cfg_.camera_height) + ")");
        const auto& box = cfg_.follow_start_box_px;
        if (cfg_.follow_tracker &&
            (box[2] < 4 || box[3] < 4 || box[0] + box[2] > float(cfg_.camera_width) ||
             box[1] + box[3] > float(cfg_.camera_height)))
            fail_at(follow_line_, "follow.start_box_px",
                    "with tracker = true, a box of at least 4 x 4 inside the " +
                        std::to_string(cfg_.camera_width) + " x " +
                        std::to_string(cfg_.camera_height) + " image is needed");
    }

private:
    [[noreturn]] void fail_at(long line, const std::string& key, const std::string& what) {
        std::ostringstream s;
        s << name_ << ":" << line << ": " << key << ": " << what;
        throw ConfigError{s.str()};
    }
    long steer_line_ = 0, throttle_line_ = 0, roi_line_ = 0, follow_line_ = 0;

    void camera(const toml::table& t) {
        keys(t, "camera",
             {{"device", [&](const toml::node& n,
                             const std::string& q) { cfg_.camera_device = text<128>(n, q); }},
              {"width",
               [&](const toml::node& n, const std::string& q) {
                   cfg_.camera_width = static_cast<int>(integer(n, q, 32, 4096));
               }},
              {"height",
               [&](const toml::node& n, const std::string& q) {
                   cfg_.camera_height = static_cast<int>(integer(n, q, 24, 4096));
               }},
              {"fps",
               [&](const toml::node& n, const std::string& q) {
                   cfg_.camera_fps = static_cast<int>(integer(n, q, 5, 120));
               }},
              {"roi_top_row",
               [&](const toml::node& n, const std::string& q) {
                   cfg_.roi_top_row = static_cast<int>(integer(n, q, 0, 4000));
                   roi_line_ = n.source().begin.line;
               }},
              {"format", [&](const toml::node& n, const std::string& q) {
                   const std::string f = choice(n, q, {"yuyv", "grey", "rgb24"});
                   cfg_.camera_format = f == "yuyv"   ? hal::PixelFormat::kYuyv
                                        : f == "grey" ? hal::PixelFormat::kLuma8
                                                      : hal::PixelFormat::kRgb8;
               }}});
    }
    void servo_channel(const toml::node& node, const std::string& q, ServoChannelConfig& c) {
        const toml::table* t = node.as_table();
        if (!t)
            fail(node, q, "expected a table (chip, channel, min_us, centre_us, max_us, reverse)");
        keys(*t, q,
             {{"chip",
               [&](const toml::node& n, const std::string& k) {
                   c.pwm.chip = static_cast<int>(integer(n, k, 0, 63));
               }},
              {"channel",
               [&](const toml::node& n, const std::string& k) {
                   c.pwm.channel = c.pca_channel = static_cast<int>(integer(n, k, 0, 15));
               }},
              {"min_us",
               [&](const toml::node& n, const std::string& k) {
                   c.cal.min.us = static_cast<std::int32_t>(integer(n, k, 500, 2500));
               }},
              {"centre_us",
               [&](const toml::node& n, const std::string& k) {
                   c.cal.centre.us = static_cast<std::int32_t>(integer(n, k, 500, 2500));
               }},
              {"max_us",
               [&](const toml::node& n, const std::string& k) {
                   c.cal.max.us = static_cast<std::int32_t>(integer(n, k, 500, 2500));
               }},
              {"reverse",
               [&](const toml::node& n, const std::string& k) { c.cal.reverse = boolean(n, k); }}});
        if (!c.cal.valid()) fail(node, q, "needs min_us < centre_us < max_us");
    }
    void servo(const toml::table& t) {
        keys(t, "servo",
             {{"kind",
               [&](const toml::node& n, const std::string& q) {
                   cfg_.servo_kind = choice(n, q, {"sysfs_pwm", "pca9685"}) == "sysfs_pwm"
                                         ? ServoKind::kSysfsPwm
                                         : ServoKind::kPca9685;
               }},
              {"rate_hz",
               [&](const toml::node& n, const std::string& q) {
                   cfg_.servo_rate_hz = static_cast<int>(integer(n, q, 40, 330));
               }},
              {"sysfs_root", [&](const toml::node& n,
                                 const std::string& q) { cfg_.sysfs_pwm_root = text<128>(n, q); }},
              {"i2c_bus",
               [&](const toml::node& n, const std::string& q) {
                   cfg_.i2c_bus = static_cast<int>(integer(n, q, 0, 255));
               }},
              {"i2c_address",
               [&](const toml::node& n, const std::string& q) {
                   cfg_.i2c_address = static_cast<int>(integer(n, q, 0x03, 0x77));
               }},
              {"oscillator_hz",
               [&](const toml::node& n, const std::string& q) {
                   cfg_.pca9685_oscillator_hz = real(n, q, 20e6, 30e6);
               }},
              {"steer",
               [&](const toml::node& n, const std::string& q) {
                   servo_channel(n, q, cfg_.servo[0]);
                   steer_line_ = n.source().begin.line;
               }},
              {"throttle", [&](const toml::node& n, const std::string& q) {
                   servo_channel(n, q, cfg_.servo[1]);
                   throttle_line_ = n.source().begin.line;
               }}});
    }
    void rc(const toml::table& t) {
        GamepadMapping& g = cfg_.gamepad;
        keys(t, "rc",
             {{"kind",
               [&](const toml::node& n, const std::string& q) {
                   cfg_.rc_kind = choice(n, q, {"gamepad", "can_bridge"}) == "gamepad"
                                      ? RcKind::kGamepad
                                      : RcKind::kCanBridge;
               }},
              {"device", [&](const toml::node& n,
                             const std::string& q) { cfg_.gamepad_device = text<128>(n, q); }},
              {"steer_axis",
               [&](const toml::node& n, const std::string& q) {
                   g.steer_axis = static_cast<int>(integer(n, q, 0, ABS_MAX));
               }},
              {"throttle_axis",
               [&](const toml::node& n, const std::string& q) {
                   g.throttle_axis = static_cast<int>(integer(n, q, 0, ABS_MAX));
               }},
              {"steer_invert",
               [&](const toml::node& n, const std::string& q) { g.steer_invert = boolean(n, q); }},
              {"throttle_invert", [&](const toml::node& n,
                                      const std::string& q) { g.throttle_invert = boolean(n, q); }},
              {"dead_band", [&](const toml::node& n,
                                const std::string& q) { g.dead_band = real(n, q, 0, 0.5); }},
              {"mode_axis",
               [&](const toml::node& n, const std::string& q) {
                   g.mode_axis = static_cast<int>(integer(n, q, -1, ABS_MAX));
               }},
              {"silence_timeout_ms",
               [&](const toml::node& n, const std::string& q) {
                   g.silence_timeout_ns = integer(n, q, 0, 60'000) * hal::kNsPerMs;
               }},
              {"mode_channel",
               [&](const toml::node& n, const std::string& q) {
                   cfg_.rc_mode_channel = g.mode_channel =
                       static_cast<std::size_t>(integer(n, q, 2, 7));
               }},
              {"steer_us",
               [&](const toml::node& n, const std::string& q) { cfg_.rc_steer = pulses(n, q); }},
              {"throttle_us",
               [&](const toml::node& n, const std::string& q) { cfg_.rc_throttle = pulses(n, q); }},
              {"mode_buttons", [&](const toml::node& n, const std::string& q) {
                   const toml::array* a = n.as_array();
                   if (!a || a->size() != 3)
                       fail(n, q, "expected three button codes [low, middle, high]");
                   for (std::size_t i = 0; i < 3; ++i)
                       g.mode_buttons[i] = static_cast<int>(integer(*a->get(i), q, 0, KEY_MAX));
               }}});
    }

    const std::string& name_;
    CarConfig& cfg_;
};

// "LINE: what" for the first input toml++ must not see, or "" with `clean` the text it may see.
// toml++ reaches __builtin_unreachable whenever it asks whether a code point U+00A1..U+0499 is
// whitespace (after a value, a backslash, a broken token...): it never sees a byte above 0x7F.
// In comments they become '?' (nothing reads a comment); anywhere else they are refused (device
// paths, names and values are ASCII).
std::string unparseable_by_tomlplusplus(std::string_view text, std::string& clean) {
    clean.assign(text);
    enum class In { kCode, kComment, kBasic, kLiteral, kMultiBasic, kMultiLiteral } in = In::kCode;
    long line = 1;
    bool line_start = true;
    const auto at = [&](std::size_t i, std::string_view s) {
        return text.substr(i, s.size()) == s;
    };
    for (std::size_t i = 0; i < text.size(); ++i) {
        const char c = text[i];
        const auto u = static_cast<unsigned char>(c);
        if ((u < 0x20 && c != '\t' && c != '\n' && c != '\r') || u == 0x7F)
            return std::to_string(line) + ": a control character (byte " + std::to_string(u) +
                   "): not a text file";
        if (c == '\n') {
            ++line;
            line_start = true;
            if (in == In::kComment || in == In::kBasic || in == In::kLiteral) in = In::kCode;
            continue;
        }
        if (u > 0x7F) {
            if (in != In::kComment)
                return std::to_string(line) +
                       ": a byte above 0x7F outside a comment (names and values are ASCII)";
            clean[i] = '?';
            continue;
        }
        switch (in) {
            case In::kComment:
                continue;
            case In::kBasic:
                if (c == '\\' && i + 1 < text.size() && (text[i + 1] == '"' || text[i + 1] == '\\'))
                    ++i;  // an escaped quote or backslash: not the string's end
                else if (c == '"')
                    in = In::kCode;
                continue;
            case In::kLiteral:
                if (c == '\'') in = In::kCode;
                continue;
            case In::kMultiBasic:
                if (c == '\\' && i + 1 < text.size() && (text[i + 1] == '"' || text[i + 1] == '\\'))
                    ++i;
                else if (at(i, "\"\"\"")) {
                    in = In::kCode;
                    i += 2;
                }
                continue;
            case In::kMultiLiteral:
                if (at(i, "\'\'\'")) {
                    in = In::kCode;
                    i += 2;
                }
                continue;
            case In::kCode:
                break;
        }
        if (line_start && c == '[') {
            // A table header (a line of a multi-line array starts with a value: a digit, a quote,
            // a sign or another '[', which is refused too: car.toml nests no arrays).
            std::size_t k = i + 1;
            if (k < text.size() && text[k] == '[') ++k;
            while (k < text.size() && (text[k] == ' ' || text[k] == '\t')) ++k;
            const char n = k < text.size() ? text[k] : '\n';
            const bool starts = (n >= 'a' && n <= 'z') || (n >= 'A' && n <= 'Z') ||
                                (n >= '0' && n <= '9') || n == '_' || n == '-' || n == '"' ||
                                n == '\'';
            if (!starts) return std::to_string(line) + ": a [table] header needs a name";
        }
        if (c != ' ' && c != '\t') line_start = false;
        if (c == '#') {
            in = In::kComment;
        } else if (at(i, "\"\"\"")) {
            in = In::kMultiBasic;
            i += 2;
        } else if (at(i, "\'\'\'")) {
            in = In::kMultiLiteral;
            i += 2;
        } else if (c == '"') {
            in = In::kBasic;
        } else if (c == '\'') {
            in = In::kLiteral;
        }
    }
    return {};
}

}  // namespace

std::string parse_car_config(std::string_view text, const std::string& name, CarConfig& cfg) {
    CarConfig out = cfg;  // nothing changes unless all of it is good
    // Two inputs toml++ 3.3 (Debian 12) cannot take, found by tests/fuzz: a control character
    // (TOML allows none but tab and line ends; a NUL in a key trips an assertion) and a table
    // header whose name starts with neither a bare-key character nor a quote ("[ = 1", "[[["):
    // its parser assumes it does (marzer/tomlplusplus#301: an abort in a debug build, undefined
    // behaviour in a release one). Both are refused here, before it sees the text.
    if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // a UTF-8 byte order mark
    std::string clean;
    if (const std::string why = unparseable_by_tomlplusplus(text, clean); !why.empty())
        return name + ":" + why;
    try {
        const toml::table root = toml::parse(clean, name);
        Reader r(name, out);
        r.section(root);
        r.across();
    } catch (const toml::parse_error& e) {
        std::ostringstream s;
        s << name << ":" << e.source().begin.line << ": " << e.description();
        return s.str();
    } catch (const ConfigError& e) {
        return e.text;
    }
    cfg = out;
    return {};
}

std::string load_car_config(const std::string& path, CarConfig& cfg) {
    std::ifstream f(path);
    if (!f) return path + ": cannot be read";
    std::stringstream s;
    s << f.rdbuf();
    return parse_car_config(s.str(), path, cfg);
}

}  // namespace solar::linux_car
