// The regression half of SOLAR (ALGORITHMS.md 4): one recursive-least-squares regression per
// output channel, trained only on samples whose target activates that channel (weighted by the
// activation), read out inside the mode the association chose. Constant cost per sample.
#pragma once

#include <Eigen/Core>
#include <array>

#include "solar/channels/modes.hpp"
#include "solar/numeric/math.hpp"

namespace solar::learn {

// How a LocalRegression learns and how far it trusts itself.
template <num::Real S>
struct RegressionParams {
    // How fast the answer may change, as the variance a coefficient may drift per lesson of its
    // channel, relative to prior_variance (a Kalman random walk). 0 never forgets: P shrinks like
    // 1/n, and a changed road takes as long to matter as the old one was taught.
    S drift{0};
    S prior_variance{100};  // initial P = prior_variance * I, and the ceiling of P's diagonal
    // A channel's estimate is shrunk towards the association's own value by
    // n / (n + shrink_weight), n its training weight (the sum of its activations): a channel
    // that never trained says nothing, one that trained on a few samples says little.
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
    void reset() noexcept {
        for (auto& t : theta_) t.setZero();
        for (auto& c : cov_) c = Cov::Identity() * p_.prior_variance;
        weight_.fill(S{0});
    }
    [[nodiscard]] const Params& params() const noexcept { return p_; }

    // One sample: features z, target value y, and the target's channel activations (u_k over
    // the active channels; values of a cos² code sum to 3/2 and are used as weights / 1.5).
    template <class Out>
    bool train(const Features& z, S y, const Out& u) noexcept {
        if (!z.allFinite() || !num::is_finite(y) || !u.valid) return false;
        const S q = p_.drift * p_.prior_variance;
        for (int o = 0; o < u.count; ++o) {
            const int k = u.index[static_cast<std::size_t>(o)];
            const S a = u.value[static_cast<std::size_t>(o)] / S{1.5};
            if (!(a > static_cast<S>(1e-6))) continue;
            Cov& cv = cov_[static_cast<std::size_t>(k)];
            Features& th = theta_[static_cast<std::size_t>(k)];
            const Features pz = cv * z;
            const S denom = S{1} / a + z.dot(pz);
            th += pz * ((y - th.dot(z)) / denom);
            cv.noalias() -= (pz / denom) * pz.transpose();
            // The coefficients may drift (a random walk of variance q per lesson): P grows by q
            // on its diagonal up to the prior variance. Where lessons inform, this is the floor
            // that keeps the gain from vanishing; elsewhere P stays bounded (no wind-up).
            if (q > S{0})
                for (int i = 0; i < P; ++i) {
                    S& d = cv(i, i);
                    d = d + q < p_.prior_variance ? d + q
                                                  : (d < p_.prior_variance ? p_.prior_variance : d);
                }
            weight_[static_cast<std::size_t>(k)] += a;
        }
        return true;
    }

    // Channel k's own estimate for features z (no shrinking).
    [[nodiscard]] S channel_value(int k, const Features& z) const noexcept {
        return theta_[static_cast<std::size_t>(k)].dot(z);
    }
    // Channel k's training weight: the sum of its activations.
    [[nodiscard]] S channel_weight(int k) const noexcept {
        return weight_[static_cast<std::size_t>(k)];
    }
    [[nodiscard]] const Features& coefficients(int k) const noexcept {
        return theta_[static_cast<std::size_t>(k)];
    }
    [[nodiscard]] const Cov& covariance(int k) const noexcept {
        return cov_[static_cast<std::size_t>(k)];
    }
    // Channel k's state element by element, for model files (regression_io.hpp checks every
    // value first; a covariance element sets its mirror too).
    void restore_weight(int k, S w) noexcept { weight_[static_cast<std::size_t>(k)] = w; }
    void restore_coefficient(int k, int i, S v) noexcept {
        theta_[static_cast<std::size_t>(k)](i) = v;
    }
    void restore_covariance(int k, int i, int j, S v) noexcept {
        Cov& c = cov_[static_cast<std::size_t>(k)];
        c(i, j) = v;
        c(j, i) = v;
    }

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
            const S trust = n > S{0} ? n / (n + p_.shrink_weight) : S{0};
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
};

}  // namespace solar::learn
