// The on-target self-test's checks, a fixed static table: each prints PASS|FAIL|SKIP with a
// detail; `mandatory` ones gate arming (solar-drive runs them as its pre-arm checks).
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>
#include <span>
#include <string_view>

#include "solar/linux_car/board.hpp"

namespace solar::selftest {

enum class Verdict : std::uint8_t { kPass, kFail, kSkip };

struct Outcome {
    Verdict verdict = Verdict::kSkip;
    std::array<char, 200> detail{};
};

struct Context {
    linux_car::LinuxCarBoard::Devices& dev;
    const linux_car::CarConfig& cfg;
    // Opening results (the devices are opened once, before the checks).
    hal::Status camera_open, servo_open, rc_open, can_open;
    // solar-drive's pre-arm run: the outputs stay neutral (the servo check moves nothing) and
    // nothing is sent on the bus.
    bool pre_arm = false;
    // The process's allocation counter (solar-selftest links one; the firmware does not).
    std::size_t (*allocation_count)() noexcept = nullptr;
};

struct Check {
    std::string_view name;
    bool mandatory;
    bool pre_arm;  // also run by solar-drive before it may arm (quick, no moving outputs)
    Outcome (*run)(Context&) noexcept;
};

template <class... A>
Outcome outcome(Verdict v, const char* fmt, A... args) noexcept {
    Outcome o;
    o.verdict = v;
    std::snprintf(o.detail.data(), o.detail.size(), fmt, args...);
    return o;
}

Outcome check_camera(Context& c) noexcept;
Outcome check_servo(Context& c) noexcept;
Outcome check_can(Context& c) noexcept;
Outcome check_rc(Context& c) noexcept;
Outcome check_storage(Context& c) noexcept;
Outcome check_watchdog(Context& c) noexcept;
Outcome check_loop(Context& c) noexcept;
Outcome check_golden(Context& c) noexcept;
Outcome check_golden_fixed(Context& c) noexcept;
Outcome check_tracker(Context& c) noexcept;

inline constexpr std::array<Check, 10> kChecks{{
    {"camera", true, true, check_camera},
    {"servo", true, true, check_servo},
    {"can", true, true, check_can},
    {"rc", true, true, check_rc},
    {"storage", true, true, check_storage},
    {"watchdog", true, true, check_watchdog},
    {"learner_golden", true, true, check_golden},
    {"learner_golden_fixed", true, true, check_golden_fixed},
    {"control_loop", true, false, check_loop},
    {"tracker", true, false, check_tracker},
}};

// Opens every device once (CAN only if an interface is configured) and returns the checks
// context with what each opening said. The watchdog is left to its check (and the loop).
inline Context open_devices(linux_car::LinuxCarBoard::Devices& dev,
                            const linux_car::CarConfig& cfg) noexcept {
    return Context{dev,
                   cfg,
                   dev.camera.open(),
                   dev.servo.open(),
                   dev.rc.open(),
                   cfg.can_interface.empty() ? hal::Status::kOk : dev.can.open()};
}

struct Summary {
    int passed = 0, failed = 0, skipped = 0;
    int mandatory_failed = 0;  // these refuse arming (names below)
    std::array<std::string_view, kChecks.size()> failed_names{};
};

// Runs the checks (all, or only the pre-arm ones) and prints one line each to `out`.
inline Summary run_checks(Context& c, bool pre_arm_only, std::FILE* out) noexcept {
    Summary s;
    for (const Check& k : kChecks) {
        if (pre_arm_only && !k.pre_arm) continue;
        c.pre_arm = pre_arm_only;
        const Outcome o = k.run(c);
        const char* word = o.verdict == Verdict::kPass   ? "PASS"
                           : o.verdict == Verdict::kFail ? "FAIL"
                                                         : "SKIP";
        std::fprintf(out, "%s %.*s: %s\n", word, static_cast<int>(k.name.size()), k.name.data(),
                     o.detail.data());
        if (o.verdict == Verdict::kPass) ++s.passed;
        if (o.verdict == Verdict::kSkip) ++s.skipped;
        if (o.verdict == Verdict::kFail) {
            ++s.failed;
            if (k.mandatory)
                s.failed_names[static_cast<std::size_t>(s.mandatory_failed++)] = k.name;
        }
    }
    std::fflush(out);
    return s;
}

}  // namespace solar::selftest
