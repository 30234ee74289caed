// qHebb associative learner over channel codes, sparse with a lazy global scale
// (ALGORITHMS.md 3-4): update and predict touch only the active input columns.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>

#include "solar/channels/code.hpp"
#include "solar/channels/decoder.hpp"
#include "solar/learn/params.hpp"
#include "solar/learn/sparse_input.hpp"
#include "solar/numeric/math.hpp"

namespace solar::learn {

namespace detail {

// x^q and x^(1/q), with fast paths for q = 1, 2, 4, 8.
template <num::Real S>
struct Power {
    int fast = 0;  // 1, 2, 4, 8, or 0 for the general path
    S q{4};
    S inv_q{0.25};

    explicit Power(double q_in = 4) noexcept { set(q_in); }
    void set(double q_in) noexcept {
        q = static_cast<S>(q_in);
        inv_q = S{1} / q;
        fast =
            (q_in == 1.0 || q_in == 2.0 || q_in == 4.0 || q_in == 8.0) ? static_cast<int>(q_in) : 0;
    }
    [[nodiscard]] S pow(S x) const noexcept {
        switch (fast) {
            case 1:
                return x;
            case 2:
                return x * x;
            case 4: {
                const S y = x * x;
                return y * y;
            }
            case 8: {
                const S y = x * x;
                const S z = y * y;
                return z * z;
            }
            default:
                return std::pow(x, q);
        }
    }
    [[nodiscard]] S root(S x) const noexcept {
        switch (fast) {
            case 1:
                return x;
            case 2:
                return num::sqrt(x);
            case 4:
                return num::sqrt(num::sqrt(x));
            case 8:
                return num::sqrt(num::sqrt(num::sqrt(x)));
            default:
                return x > S{0} ? std::pow(x, inv_q) : S{0};
        }
    }
};

}  // namespace detail

// Inputs M, output channels K (compile time), scalar S. The linkage C = (s·D)^(1/q) is kept
// as D and a lazy scale s; the q-th roots of D, the column sums, the output marginal and the
// output Gram matrix are cached and refreshed only where an update touched. Large: construct
// it in static storage or as a member of a statically allocated object, never on the stack.
template <int M, int K, num::Real S = float>
class QHebb {
public:
    static_assert(M >= 1 && K >= 3, "need at least one input and three output channels");
    using Scalar = S;
    using Output = channels::Dense<S, K>;
    static constexpr int kInputs = M;
    static constexpr int kOutputs = K;

    QHebb() noexcept { reset(Params{}); }

    // Forgets everything and takes the given parameters; false (and no change) if invalid.
    bool reset(const Params& p) noexcept {
        if (!p.valid()) return false;
        params_ = p;
        power_.set(p.q);
        d_.fill(S{0});
        root_.fill(S{0});
        colsum_.fill(S{0});
        weight_.fill(p.weighting == Weighting::kNone ? S{1} : S{0});
        marginal_.fill(S{0});
        gram_.fill(S{0});
        s_ = S{1};
        samples_ = 0;
        rejected_ = 0;
        renormalisations_ = 0;
        return true;
    }

    [[nodiscard]] const Params& params() const noexcept { return params_; }
    [[nodiscard]] std::uint64_t samples() const noexcept { return samples_; }
    [[nodiscard]] std::uint64_t rejected() const noexcept { return rejected_; }
    [[nodiscard]] std::uint64_t renormalisations() const noexcept { return renormalisations_; }
    [[nodiscard]] S scale() const noexcept { return s_; }

    // A demonstration: input v was seen with output code u.
    template <class In, class Out>
    Result update(const In& v, const Out& u) noexcept {
        return accumulate(v, u, params_.gamma);
    }

    // Feedback on the action a just executed for input v: positive strengthens, negative
    // weakens their association (ALGORITHMS.md 4).
    template <class In, class Out>
    Result reinforce(const In& v, const Out& a, bool positive) noexcept {
        if (positive) return accumulate(v, a, params_.gamma_positive);
        if (!check(v, a)) return v.valid ? Result::kRejectedOutput : Result::kRejectedInput;
        const S g = static_cast<S>(params_.gamma_negative) / s_;
        for (int e = 0; e < v.count; ++e) {
            const int j = v.index[static_cast<std::size_t>(e)];
            const S vj = v.value[static_cast<std::size_t>(e)];
            for (int o = 0; o < a.count; ++o) {
                const int k = a.index[static_cast<std::size_t>(o)];
                const S dec = g * power_.pow(a.value[static_cast<std::size_t>(o)] * vj);
                const S old = d_[at(k, j)];
                set_element(k, j, old > dec ? old - dec : S{0});
            }
            refresh_weight(j);
        }
        return Result::kOk;
    }

    // û = Σ_j w_j v_j C(:, j) over the active inputs. False (and û = 0) for a refused input.
    // If no active input is specific (all weights 0: with KL weighting, an output that has
    // always been the same), every input votes with weight 1 instead of û being empty.
    template <class In>
    bool predict(const In& v, Output& u) const noexcept {
        u.setZero();
        if (!v.valid) return false;
        accumulate_prediction(v, u, true);
        if (params_.weighting != Weighting::kNone && !(u.sum() > S{0}))
            accumulate_prediction(v, u, false);
        if (!params_.normalise_columns) u *= power_.root(s_);
        if (params_.marginal_power > 0) {
            S total{0};
            for (const S m : marginal_) total += m;
            if (total > S{0})
                for (int k = 0; k < K; ++k) {
                    const S p = marginal_[static_cast<std::size_t>(k)] / total;
                    u(k) = p > S{0} ? u(k) / std::pow(p, static_cast<S>(params_.marginal_power))
                                    : S{0};
                }
        }
        return true;
    }

    // Self-assessment (ALGORITHMS.md 4): how well the observed input matches the input this
    // action is expected with, v̂ = Σ_k a_k C(k, :) / ‖C(k, :)‖; cosine in [0, 1]. The reverse
    // association is read from C itself (its transpose), so it costs no extra memory.
    template <class In, class Out>
    [[nodiscard]] S match(const In& v, const Out& a) const noexcept {
        if (!v.valid || !a.valid || v.count == 0 || a.count == 0) return S{0};
        std::array<S, static_cast<std::size_t>(K)> coef{};
        for (int o = 0; o < a.count; ++o) {
            const int k = a.index[static_cast<std::size_t>(o)];
            const S n = num::sqrt(gram_[static_cast<std::size_t>(k * K + k)]);
            if (n > S{0})
                coef[static_cast<std::size_t>(k)] += a.value[static_cast<std::size_t>(o)] / n;
        }
        S dot{0}, vv{0};
        for (int e = 0; e < v.count; ++e) {
            const int j = v.index[static_cast<std::size_t>(e)];
            const S vj = v.value[static_cast<std::size_t>(e)];
            vv += vj * vj;
            const S* col = &root_[at(0, j)];
            for (int k = 0; k < K; ++k) dot += vj * coef[static_cast<std::size_t>(k)] * col[k];
        }
        S hh{0};
        for (int k = 0; k < K; ++k)
            for (int l = 0; l < K; ++l)
                hh += coef[static_cast<std::size_t>(k)] * coef[static_cast<std::size_t>(l)] *
                      gram_[static_cast<std::size_t>(k * K + l)];
        if (!(hh > S{0}) || !(vv > S{0})) return S{0};
        const S c = dot / (num::sqrt(hh) * num::sqrt(vv));
        return c < S{0} ? S{0} : (c > S{1} ? S{1} : c);
    }

    struct Assessment {
        S match{0};
        bool may_self_reinforce = false;  // confident: it may learn from its own action
        bool should_ask = true;           // unsure: slow down and ask for supervision
    };
    template <class In, class Out>
    [[nodiscard]] Assessment assess(const In& v, const Out& action, S coherence) const noexcept {
        Assessment r;
        r.match = match(v, action);
        r.may_self_reinforce = r.match >= static_cast<S>(params_.match_high) &&
                               coherence >= static_cast<S>(params_.coherence_high);
        r.should_ask = r.match < static_cast<S>(params_.match_low) ||
                       coherence < static_cast<S>(params_.coherence_low);
        return r;
    }

    // C(k, j), the linkage itself.
    [[nodiscard]] S linkage(int k, int j) const noexcept {
        return power_.root(s_) * root_[at(k, j)];
    }
    // Σ_j C(k, j) and Σ_j C(k, j) C(l, j), from the caches the prediction and the match read.
    [[nodiscard]] S output_marginal(int k) const noexcept {
        return power_.root(s_) * marginal_[static_cast<std::size_t>(k)];
    }
    [[nodiscard]] S output_gram(int k, int l) const noexcept {
        const S r = power_.root(s_);
        return r * r * gram_[static_cast<std::size_t>(k * K + l)];
    }
    [[nodiscard]] S column_weight(int j) const noexcept {
        return weight_[static_cast<std::size_t>(j)];
    }

    // Raw state for model files: D (column-major, K per column), and its scale.
    [[nodiscard]] const std::array<S, static_cast<std::size_t>(K) * M>& raw() const noexcept {
        return d_;
    }
    [[nodiscard]] const std::array<S, static_cast<std::size_t>(M)>& weights() const noexcept {
        return weight_;
    }
    // Replaces the state with D, the input weights, scale and sample count (model loading);
    // the derivable caches are rebuilt from D.
    void restore(const Params& p, const std::array<S, static_cast<std::size_t>(K) * M>& d,
                 const std::array<S, static_cast<std::size_t>(M)>& weights, S scale,
                 std::uint64_t samples) noexcept {
        reset(p);
        d_ = d;
        s_ = scale;
        samples_ = samples;
        rebuild();
        weight_ = weights;
    }

private:
    template <class In>
    void accumulate_prediction(const In& v, Output& u, bool weighted) const noexcept {
        u.setZero();
        for (int e = 0; e < v.count; ++e) {
            const int j = v.index[static_cast<std::size_t>(e)];
            S f = (weighted ? weight_[static_cast<std::size_t>(j)] : S{1}) *
                  v.value[static_cast<std::size_t>(e)];
            if (params_.normalise_columns) {
                const S cs = colsum_[static_cast<std::size_t>(j)];
                if (!(cs > S{0})) continue;
                f /= cs;
            }
            if (f == S{0}) continue;
            const S* col = &root_[at(0, j)];
            for (int k = 0; k < K; ++k) u(k) += f * col[k];
        }
    }

    [[nodiscard]] static constexpr std::size_t at(int k, int j) noexcept {
        return static_cast<std::size_t>(j) * static_cast<std::size_t>(K) +
               static_cast<std::size_t>(k);
    }

    template <class In, class Out>
    bool check(const In& v, const Out& u) noexcept {
        if (!v.valid || !u.valid) {
            ++rejected_;
            return false;
        }
        return true;
    }

    template <class In, class Out>
    Result accumulate(const In& v, const Out& u, double rate) noexcept {
        if (!check(v, u)) return v.valid ? Result::kRejectedOutput : Result::kRejectedInput;
        if (rate <= 0) return Result::kOk;
        s_ *= static_cast<S>(1.0 - rate);
        const S inc = static_cast<S>(rate) / s_;
        for (int e = 0; e < v.count; ++e) {
            const int j = v.index[static_cast<std::size_t>(e)];
            const S vj = v.value[static_cast<std::size_t>(e)];
            for (int o = 0; o < u.count; ++o) {
                const int k = u.index[static_cast<std::size_t>(o)];
                const S x = power_.pow(u.value[static_cast<std::size_t>(o)] * vj) * inc;
                set_element(k, j, d_[at(k, j)] + x);
            }
            refresh_weight(j);
        }
        ++samples_;
        if (s_ < static_cast<S>(params_.renormalise_below)) renormalise();
        return Result::kOk;
    }

    // Writes D(k, j) and keeps roots, column sum, marginal and Gram matrix in step. O(K).
    void set_element(int k, int j, S value) noexcept {
        const std::size_t i = at(k, j);
        const S old_root = root_[i];
        const S new_root = power_.root(value);
        const S delta = new_root - old_root;
        d_[i] = value;
        root_[i] = new_root;
        colsum_[static_cast<std::size_t>(j)] += delta;
        marginal_[static_cast<std::size_t>(k)] += delta;
        const S* col = &root_[at(0, j)];
        for (int l = 0; l < K; ++l) {
            if (l == k) continue;
            gram_[static_cast<std::size_t>(k * K + l)] += delta * col[l];
            gram_[static_cast<std::size_t>(l * K + k)] += delta * col[l];
        }
        gram_[static_cast<std::size_t>(k * K + k)] += new_root * new_root - old_root * old_root;
    }

    void refresh_weight(int j) noexcept {
        if (params_.weighting == Weighting::kNone) return;
        const S* col = &root_[at(0, j)];
        const S cs = colsum_[static_cast<std::size_t>(j)];
        S w{0};
        if (cs > S{0}) {
            if (params_.weighting == Weighting::kCoherence) {
                // Coherence of the column's strongest 3-channel window.
                int best = 0;
                S best_sum{-1};
                for (int l = 0; l + 2 < K; ++l) {
                    const S sum = col[l] + col[l + 1] + col[l + 2];
                    if (sum > best_sum) best_sum = sum, best = l;
                }
                const S kappa =
                    channels::detail::window_coherence(col[best], col[best + 1], col[best + 2]);
                w = std::pow(kappa, static_cast<S>(params_.coherence_power));
            } else {
                S total{0};
                for (const S m : marginal_) total += m;
                for (int k = 0; k < K; ++k) {
                    const S p = col[k] / cs;
                    const S pm =
                        total > S{0} ? marginal_[static_cast<std::size_t>(k)] / total : S{0};
                    if (p > S{0} && pm > S{0}) w += p * num::log(p / pm);
                }
            }
        }
        weight_[static_cast<std::size_t>(j)] = w;
    }

    // Folds the scale back into D (rare): every cached quantity scales exactly.
    void renormalise() noexcept {
        const S r = power_.root(s_);
        for (S& x : d_) x *= s_;
        for (S& x : root_) x *= r;
        for (S& x : colsum_) x *= r;
        for (S& x : marginal_) x *= r;
        for (S& x : gram_) x *= r * r;
        s_ = S{1};
        ++renormalisations_;
    }

    // Recomputes every cache from D (after loading a model).
    void rebuild() noexcept {
        colsum_.fill(S{0});
        marginal_.fill(S{0});
        gram_.fill(S{0});
        for (int j = 0; j < M; ++j) {
            for (int k = 0; k < K; ++k) {
                const S r = power_.root(d_[at(k, j)]);
                root_[at(k, j)] = r;
                colsum_[static_cast<std::size_t>(j)] += r;
                marginal_[static_cast<std::size_t>(k)] += r;
            }
            const S* col = &root_[at(0, j)];
            for (int k = 0; k < K; ++k)
                for (int l = 0; l < K; ++l)
                    gram_[static_cast<std::size_t>(k * K + l)] += col[k] * col[l];
        }
    }

    Params params_{};
    detail::Power<S> power_{};
    std::array<S, static_cast<std::size_t>(K) * M> d_{};
    std::array<S, static_cast<std::size_t>(K) * M> root_{};
    std::array<S, static_cast<std::size_t>(M)> colsum_{};
    std::array<S, static_cast<std::size_t>(M)> weight_{};
    std::array<S, static_cast<std::size_t>(K)> marginal_{};
    std::array<S, static_cast<std::size_t>(K) * K> gram_{};
    S s_{1};
    std::uint64_t samples_ = 0;
    std::uint64_t rejected_ = 0;
    std::uint64_t renormalisations_ = 0;
};

}  // namespace solar::learn
