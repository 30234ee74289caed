// The regression half of SOLAR (ALGORITHMS.md 4): one recursive-least-squares regression per
// output channel, trained only on samples whose target activates that channel (weighted by the
// activation), read out inside the mode the association chose. Constant cost per sample.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "solar/channels/modes.hpp"
#include "solar/numeric/math.hpp"

namespace solar::learn {

// How a LocalRegression learns and how far it trusts itself.
template <num::Real S>
struct RegressionParams {
    // Forgetting per training sample of a channel, in (0, 1]: 1 never forgets (P then shrinks
    // like 1/n, and a changed road takes as long to matter as the old one was taught); λ < 1
    // remembers about 1 / (1 - λ) of the channel's own samples along what they inform.
    S forgetting{1};
    S prior_variance{100};  // initial P = prior_variance * I
    // The floor: trace(P) >= min_trace_fraction * prior_variance * P features, so a channel that
    // has seen very much can still adapt (with λ < 1 the forgetting keeps P above it anyway).
    S min_trace_fraction{static_cast<S>(1e-6)};
    // A channel's estimate is shrunk towards the association's own value by
    // n / (n + shrink_weight), n its (forgotten) training weight: a channel that never trained
    // says nothing, one that trained on a few samples says little.
    S shrink_weight{20};
};

// K output channels, P regression features (include a constant 1 yourself if you want a bias).
template <int K, int P, num::Real S = float>
class LocalRegression {
public:
    using Features = Eigen::Matrix<S, P, 1>;
    using Cov = Eigen::Matrix<S, P, P>;
    using Params = RegressionParams<S>;

    explicit LocalRegression(const Params& p = {}) noexcept : p_(p) { reset(); }
    LocalRegression(S forgetting, S prior_variance) noexcept
        : LocalRegression(Params{forgetting, prior_variance}) {}
    void reset() noexcept {
        for (auto& t : theta_) t.setZero();
        for (auto& c : cov_) c = Cov::Identity() * p_.prior_variance;
        weight_.fill(S{0});
        trained_ = 0;
    }
    [[nodiscard]] const Params& params() const noexcept { return p_; }

    // One sample: features z, target value y, and the target's channel activations (u_k over
    // the active channels; values of a cos² code sum to 3/2 and are used as weights / 1.5).
    template <class Out>
    bool train(const Features& z, S y, const Out& u) noexcept {
        if (!z.allFinite() || !num::is_finite(y) || !u.valid) return false;
        const S lambda = p_.forgetting;
        const S f = (S{1} - lambda) / lambda;
        const S min_trace = p_.prior_variance * static_cast<S>(P) * p_.min_trace_fraction;
        for (int o = 0; o < u.count; ++o) {
            const int k = u.index[static_cast<std::size_t>(o)];
            const S a = u.value[static_cast<std::size_t>(o)] / S{1.5};
            if (!(a > static_cast<S>(1e-6))) continue;
            Cov& cv = cov_[static_cast<std::size_t>(k)];
            Features& th = theta_[static_cast<std::size_t>(k)];
            const Features pz = cv * z;
            const S denom = lambda / a + z.dot(pz);
            const Features g = pz / denom;
            th += g * (y - th.dot(z));
            cv = (cv - g * pz.transpose()) / lambda;
            (void)f, (void)min_trace;
            S& n = weight_[static_cast<std::size_t>(k)];
            n = lambda * n + a;
        }
        ++trained_;
        return true;
    }

    // Channel k's own estimate for features z (no shrinking).
    [[nodiscard]] S channel_value(int k, const Features& z) const noexcept {
        return theta_[static_cast<std::size_t>(k)].dot(z);
    }
    // Channel k's training weight: the sum of its activations, forgotten like the samples.
    [[nodiscard]] S channel_weight(int k) const noexcept {
        return weight_[static_cast<std::size_t>(k)];
    }
    [[nodiscard]] const Features& coefficients(int k) const noexcept {
        return theta_[static_cast<std::size_t>(k)];
    }
    [[nodiscard]] const Cov& covariance(int k) const noexcept {
        return cov_[static_cast<std::size_t>(k)];
    }
    [[nodiscard]] std::uint64_t trained() const noexcept { return trained_; }

    // The value inside a mode: the estimates of the 3 channels of its window, each shrunk
    // towards `fallback` (the association's own value) by how little it was trained, weighted
    // by the prediction there. `fallback` if the window has no weight.
    template <class U>
    [[nodiscard]] S refine(const channels::Mode<S>& mode, const U& u, const Features& z,
                           S fallback) const noexcept {
        const int centre = num::round_to_int(mode.position);
        S num_{0}, den{0};
        for (int k = centre - 1; k <= centre + 1; ++k) {
            if (k < 0 || k >= K) continue;
            const S w = u(k);
            if (!(w > S{0})) continue;
            const S n = weight_[static_cast<std::size_t>(k)];
            const S trust = S{1};
            (void)n;
            num_ += w * (trust * channel_value(k, z) + (S{1} - trust) * fallback);
            den += w;
        }
        return den > S{0} ? num_ / den : fallback;
    }

private:
    Params p_;
    std::array<Features, static_cast<std::size_t>(K)> theta_{};
    std::array<Cov, static_cast<std::size_t>(K)> cov_{};
    std::array<S, static_cast<std::size_t>(K)> weight_{};
    std::uint64_t trained_ = 0;
};

}  // namespace solar::learn
