// The learner's run-time parameters (stored in model files) and result codes.
#pragma once

#include <cmath>
#include <cstdint>
#include <string_view>

namespace solar::learn {

// How input channels are weighted by their specificness (ALGORITHMS.md 3).
enum class Weighting : std::uint8_t {
    kNone = 0,        // every active input votes with weight 1
    kCoherence = 1,   // w_j = κ_j^p, κ of the column's strongest 3-channel window
    kDivergence = 2,  // w_j = KL(column_j / sum ‖ output marginal)^p (Params::divergence_power)
};

inline constexpr int kMaxDivergencePower = 8;  // Params::divergence_power is 1..this
[[nodiscard]] constexpr bool divergence_power_ok(int p) noexcept {
    return p >= 1 && p <= kMaxDivergencePower;
}

struct Params {
    double q = 4.0;                // qHebb power: 1 averages, large q tends to a maximum
    double gamma = 0.05;           // forgetting/learning rate of a demonstration
    double gamma_positive = 0.05;  // rate of positive reinforcement
    double gamma_negative = 0.05;  // rate of negative reinforcement
    Weighting weighting = Weighting::kNone;
    double coherence_power = 4.0;      // p of the coherence weighting
    int divergence_power = 1;          // w_j = KL^p, p in 1..kMaxDivergencePower
    bool normalise_columns = false;    // each input votes with a conditional density
    double marginal_power = 0.0;       // divide the prediction by marginal^power (0 = off)
    double renormalise_below = 1e-12;  // fold the lazy scale back in when it gets this small
    // Self-assessment thresholds (match in [0, 1], coherence in [0, 1]).
    double match_high = 0.8;
    double match_low = 0.4;
    double coherence_high = 0.8;
    double coherence_low = 0.4;

    [[nodiscard]] constexpr bool valid() const noexcept {
        auto in = [](double x, double lo, double hi) { return x >= lo && x <= hi; };
        return in(q, 0.5, 64) && in(gamma, 1e-9, 0.999) && in(gamma_positive, 0, 0.999) &&
               in(gamma_negative, 0, 1) && in(coherence_power, 0, 64) && in(marginal_power, 0, 4) &&
               in(renormalise_below, 1e-200, 0.5) && in(match_low, 0, 1) && in(match_high, 0, 1) &&
               in(coherence_low, 0, 1) && in(coherence_high, 0, 1) &&
               divergence_power_ok(divergence_power) && static_cast<std::uint8_t>(weighting) <= 2;
    }
    friend constexpr bool operator==(const Params&, const Params&) = default;
};

// Whether valid parameters stay representable in a scalar whose largest value is `scalar_max`
// for a learner with `inputs` input channels: the lazy scale falls to renormalise_below·(1-γ)
// before it is folded back, so increments reach γ/s and the Gram matrix holds `inputs` terms of
// (1/s)^(2/q); both must stay a millionth below the maximum (float: renormalise_below above
// ~1e-32, and above ~5e-15 for q = 1 with 10^4 inputs).
[[nodiscard]] inline bool fits_scalar(const Params& p, double scalar_max, double inputs) noexcept {
    if (!p.valid()) return false;
    const double s_min =
        p.renormalise_below * (1.0 - (p.gamma > p.gamma_positive ? p.gamma : p.gamma_positive));
    const double limit = scalar_max * 1e-6;
    if (!(1.0 / s_min < limit)) return false;
    return 2.0 / p.q * -std::log(s_min) < std::log(limit / inputs);
}

// Whether valid parameters suit the fixed-point learner (QHebb over q16_16, roots stored in
// uq2_14) with `inputs` input channels: q is 1, 2, 4 or 8 (powers and roots are exact chains of
// products and integer square roots); the lazy scale (kept in q31_32) stays at or above 1/256
// and each rate moves it by 64 units of 2^-32 or more there; the roots, at most (1/s)^(1/q), stay
// below 3.9 of uq2_14's 4 (q = 8: below 2, where r^8 reaches the top of uq8_56); and the Gram
// matrix's sums (16 per input at most) stay within q31_32. E.g. q 4 with renormalise_below 1/128:
// roots up to 3.37.
[[nodiscard]] inline bool fits_fixed(const Params& p, double inputs) noexcept {
    if (!p.valid()) return false;
    if (!(p.q == 1 || p.q == 2 || p.q == 4 || p.q == 8)) return false;
    const double s_min =
        p.renormalise_below * (1.0 - (p.gamma > p.gamma_positive ? p.gamma : p.gamma_positive));
    if (!(s_min >= 1.0 / 256)) return false;
    const double root_max = std::pow(1.0 / s_min, 1.0 / p.q);
    if (!(root_max < (p.q == 8 ? 2.0 : 3.9))) return false;
    // The scale (q31_32) must still decay visibly at its smallest: γ s 2^32 of at least 64 units.
    for (const double g : {p.gamma, p.gamma_positive, p.gamma_negative})
        if (g > 0 && g * s_min * 4294967296.0 < 64) return false;
    return inputs * 16 < 2147483648.0;
}

enum class Result : std::uint8_t {
    kOk = 0,
    kRejectedInput,   // NaN/inf/negative feature, bad index: nothing was learned
    kRejectedOutput,  // the target code was not usable
    kBadParams,
};

[[nodiscard]] constexpr std::string_view to_string(Result r) noexcept {
    switch (r) {
        case Result::kOk:
            return "ok";
        case Result::kRejectedInput:
            return "rejected_input";
        case Result::kRejectedOutput:
            return "rejected_output";
        case Result::kBadParams:
            return "bad_params";
    }
    return "unknown";
}

}  // namespace solar::learn
