// The control-loop check: the drive loop's 1,000 steps over the fakes allocate nothing after
// start-up and stay within the loop budget on this CPU.
#include "checks.hpp"
#include "loop_probe.hpp"

namespace solar::selftest {

Outcome check_loop(Context& c) noexcept {
    if (!c.allocation_count)
        return outcome(Verdict::kFail, "no allocation counter in this program");
    static drive::Brain brain;  // large: static storage, as on the car
    static FakesBoard::Devices dev;
    brain.reset();
    const LoopProbe p = probe_loop(brain, dev, c.allocation_count);
    const double budget_ms = static_cast<double>(drive::SafetyConfig{}.loop_budget_ns) * 1e-6;
    const bool ok =
        p.allocations == 0 && p.lessons > 900 && p.predictions > 900 && p.step_p99_ms <= budget_ms;
    return outcome(
        ok ? Verdict::kPass : Verdict::kFail,
        "%llu steps: %llu allocations after start-up, %llu lessons, step p99 %.2f ms "
        "max %.2f ms (budget %.0f ms)",
        static_cast<unsigned long long>(p.steps), static_cast<unsigned long long>(p.allocations),
        static_cast<unsigned long long>(p.lessons), p.step_p99_ms, p.step_max_ms, budget_ms);
}

}  // namespace solar::selftest
