// qHebb associative learner over channel codes, sparse with a lazy global scale
// (ALGORITHMS.md 3-4): update and predict touch only the active input columns.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "solar/channels/code.hpp"
#include "solar/channels/decoder.hpp"
#include "solar/learn/params.hpp"
#include "solar/learn/sparse_input.hpp"
#include "solar/numeric/math.hpp"

namespace solar::learn {

namespace detail {

// Whether Eigen vectorises here (SSE, NEON; not a Cortex-M3).
#if defined(EIGEN_VECTORIZE)
inline constexpr bool kSimd = true;
#else
inline constexpr bool kSimd = false;
#endif

// The formats a learner over scalar S keeps its state in. Floating point: S throughout, with
// C^q's accumulation D kept beside its root. Fixed point (q16_16): the linkage's root in 16 bits
// (uq2_14) and nothing else per element (D is its q-th power, formed exactly when an update
// needs it, in uq8_56), sums over all inputs in q31_32, differences of roots in Q17.14.
template <num::Real S>
struct Formats {
    using Link = S;    // one linkage element: C's root under the lazy scale
    using Diff = S;    // a difference of two Link values
    using Acc = S;     // a sum over all inputs (marginal, Gram matrix, prediction)
    using Pow = S;     // D = Link^q, the domain updates add in
    using Weight = S;  // an input's vote w_j (KL^p reaches 1e-9 and 20)
    using Scale = S;   // the lazy scale s (it decays by a factor 1 - γ, γ down to 5e-4)
    static constexpr bool kKeepsPower = true;  // D stored beside its root
};
template <>
struct Formats<num::q16_16> {
    using Link = num::uq2_14;
    using Diff = num::Fixed<std::int32_t, 14>;
    using Acc = num::q31_32;
    using Pow = num::uq8_56;
    using Weight = num::Fixed<std::int32_t, 26>;  // Q5.26: [-32, 32), 1.5e-8
    using Scale = num::q31_32;  // q16_16 would stall: (1 - γ) s rounds back to s below γ 2^-16/s
    static constexpr bool kKeepsPower = false;
};

// x^q and x^(1/q), with fast paths for q = 1, 2, 4, 8.
template <num::Real S>
struct Power {
    using Link = typename Formats<S>::Link;
    using Pow = typename Formats<S>::Pow;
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
    [[nodiscard]] S pow(S x) const noexcept { return fast ? squarings(x) : std::pow(x, q); }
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
    // root() of every element of a batch, as a plain loop: Eigen's packet sqrt for float is an
    // approximation under EIGEN_FAST_MATH (its default), and the roots an update writes must
    // equal those rebuild() recomputes. With -fno-math-errno (the build's) the compiler
    // vectorises the loop with the exact square root instructions.
    // The switch is outside the loops so that they vectorise.
    template <int N>
    [[nodiscard]] Eigen::Array<S, N, 1> root_batch(const Eigen::Array<S, N, 1>& x) const noexcept {
        Eigen::Array<S, N, 1> r;
        switch (fast) {
            case 1:
                return x;
            case 2:
                for (int i = 0; i < N; ++i) r(i) = num::sqrt(x(i));
                return r;
            case 4:
                for (int i = 0; i < N; ++i) r(i) = num::sqrt(num::sqrt(x(i)));
                return r;
            case 8:
                for (int i = 0; i < N; ++i) r(i) = num::sqrt(num::sqrt(num::sqrt(x(i))));
                return r;
            default:
                for (int i = 0; i < N; ++i) r(i) = root(x(i));
                return r;
        }
    }
    // pow() of every element of a batch (the same products, elementwise: the same values).
    template <int N>
    [[nodiscard]] Eigen::Array<S, N, 1> pow_batch(const Eigen::Array<S, N, 1>& x) const noexcept {
        if (fast) return squarings(x);
        Eigen::Array<S, N, 1> r;
        for (int i = 0; i < N; ++i) r(i) = std::pow(x(i), q);
        return r;
    }
    // x^fast for fast in {1, 2, 4, 8} by repeated squaring, of a scalar or elementwise of an array.
    template <class T>
    [[nodiscard]] T squarings(const T& x) const noexcept {
        T y = x;
        for (int f = fast; f > 1; f /= 2) y = y * y;
        return y;
    }
    // The same in the learner's storage formats (all S here).
    [[nodiscard]] Pow pow_link(Link x) const noexcept { return pow(x); }
    [[nodiscard]] Pow pow_value(S x) const noexcept { return pow(x); }
    [[nodiscard]] Link root_link(Pow x) const noexcept { return root(x); }
};

// Fixed point: q ∈ {1, 2, 4, 8} only (QHebb::fits refuses others). Powers of a uq2_14 root are
// exact in uq8_56 for q ≤ 4 (q = 8: from r^4 truncated to 2^-28, so roots must stay below 2);
// roots by chains of integer square roots, rounded to nearest at the end (error ≤ ½ ulp of
// uq2_14 plus 2^-16 ulp from the truncated inner roots).
template <>
struct Power<num::q16_16> {
    using S = num::q16_16;
    using Link = num::uq2_14;
    using Pow = num::uq8_56;
    int fast = 4;
    S q{4};

    explicit Power(double q_in = 4) noexcept { set(q_in); }
    void set(double q_in) noexcept {
        q = static_cast<S>(q_in);
        fast =
            (q_in == 1.0 || q_in == 2.0 || q_in == 4.0 || q_in == 8.0) ? static_cast<int>(q_in) : 0;
    }
    [[nodiscard]] Pow pow_link(Link x) const noexcept {
        const std::uint64_t r = x.raw();  // 14 fraction bits, below 2^16
        switch (fast) {
            case 1:
                return Pow::from_raw(r << 42);
            case 2:
                return Pow::from_raw((r * r) << 28);
            case 8: {
                const std::uint64_t r4 = (r * r) * (r * r) >> 28;  // 28 fraction bits
                if (r4 >> 32) return Pow::max();                   // r ≥ 2: r^8 ≥ 256
                return Pow::from_raw(r4 * r4);
            }
            default:
                return Pow::from_raw((r * r) * (r * r));  // 56 fraction bits, below 256
        }
    }
    [[nodiscard]] Pow pow_value(S x) const noexcept { return pow_link(Link{x}); }
    [[nodiscard]] Link root_link(Pow x) const noexcept {
        const std::uint64_t d = x.raw();  // 56 fraction bits
        std::uint64_t r = 0;              // the root with `bits` fraction bits
        int bits = 0;
        switch (fast) {
            case 1:
                r = d, bits = 56;
                break;
            case 2:
                r = num::fx::isqrt_floor(d), bits = 28;
                break;
            case 8:
                r = num::fx::isqrt_floor(num::fx::isqrt_floor(num::fx::isqrt_floor(d) << 32) << 32);
                bits = 31;  // ((56 / 2 + 32) / 2 + 32) / 2
                break;
            default:
                r = num::fx::isqrt_floor(num::fx::isqrt_floor(d) << 32), bits = 30;
                break;
        }
        return Link::from_raw(num::fx::saturate<std::uint16_t>(
            false, num::fx::shift_round(num::fx::U128{0, r}, bits - 14)));
    }
    [[nodiscard]] S root(S x) const noexcept {
        switch (fast) {
            case 1:
                return x;
            case 2:
                return num::sqrt(x);
            case 8:
                return num::sqrt(num::sqrt(num::sqrt(x)));
            default:
                return num::sqrt(num::sqrt(x));
        }
    }
};

}  // namespace detail

// Inputs M, output channels K (compile time), scalar S. The linkage C = (s·D)^(1/q) is kept
// as D and a lazy scale s; the q-th roots of D, the column sums and per-column statistics
// (coherence weight, Σ p log p) are cached and recomputed for the columns an update touched;
// the output marginal and Gram matrix are updated incrementally (the Gram matrix once per
// update, from the sums of its columns' changes) and recomputed exactly at every
// renormalisation (float increments drift otherwise). In floating point each root also keeps
// its r log r, so a column's Σ p log p = Σ r log r / Σ r - log Σ r costs one logarithm, and an
// update works through its columns in batches whose roots and logarithms are whole-array
// (vectorised) operations. Divergence weights are computed at
// predict time against the current marginal, so they never go stale. Large: construct it in
// static storage or as a member of a statically allocated object, never on the stack.
// In fixed point (S = q16_16) only the roots are stored, in 16 bits (Formats above): D is their
// q-th power, formed exactly where an update adds to it, and the sums over inputs are exact.
// There û comes back multiplied by a power of two that puts its largest element in [1, 2)
// (block floating point: KL-weighted votes can be 1e-4 in all): its modes, their order,
// positions and coherence are those of û, its evidence is relative (ratios between modes hold).
template <int M, int K, num::Real S = float>
class QHebb {
    using F = detail::Formats<S>;
    using Link = typename F::Link;
    using Diff = typename F::Diff;
    using Acc = typename F::Acc;
    using Pow = typename F::Pow;
    using Weight = typename F::Weight;
    static constexpr bool kFixed = num::is_fixed_v<S>;
    static_assert(!kFixed || std::is_same_v<S, num::q16_16>,
                  "the fixed-point learner computes in q16_16 (Formats<q16_16>)");
    static constexpr std::size_t kElements = static_cast<std::size_t>(K) * M;
    // Floating point keeps each root's r log r (fixed point recomputes Σ p log p per element).
    static constexpr bool kTracksTerms = !kFixed;
    // Floating point on a machine with SIMD (SSE, NEON) predicts over whole packets of a column;
    // elsewhere (a Cortex-M3's soft float) a packet would only add the padding's work and code.
    static constexpr bool kPacketPredict = !kFixed && detail::kSimd;

    // Floating point reads columns in whole packets (4 floats): P's rows and the log marginal
    // are padded to them, and the roots and terms end in kPad spare zeros for the last
    // column's tail.
    static constexpr int kRows = kFixed ? K : (K + 3) / 4 * 4;
    static constexpr std::size_t kPad = static_cast<std::size_t>(kRows - K);
    template <int N>
    using Batch = Eigen::Array<S, N, 1>;

public:
    static_assert(M >= 1 && K >= 3, "need at least one input and three output channels");
    using Scalar = S;
    using Scale = typename F::Scale;  // the lazy scale's format (S, or q31_32 in fixed point)
    using Output = channels::Dense<S, K>;
    // What a model file holds per element: D in floating point, the root in fixed point.
    using Stored = std::conditional_t<F::kKeepsPower, Pow, Link>;
    static constexpr int kInputs = M;
    static constexpr int kOutputs = K;
    // What match() needs of an input, whatever the action: t = C v under the lazy scale (zero in
    // the padding) and ‖v‖²; from project(), or from predict() in its pass over the columns.
    // Valid until the learner next changes (an update, reinforcement or restore): match() pairs
    // it with the current Gram matrix.
    struct Projection {
        std::array<Acc, static_cast<std::size_t>(kRows)> t{};
        Acc vv{0};
        bool valid = false;  // false: a refused or empty input (its match is 0)
    };

    QHebb() noexcept { reset(default_params()); }

    // Params{} for floating point; for fixed point the same with renormalise_below 1/128 (the
    // lazy scale must stay well inside q16_16, see fits_fixed).
    [[nodiscard]] static constexpr Params default_params() noexcept {
        Params p;
        if constexpr (kFixed) p.renormalise_below = 1.0 / 128;
        return p;
    }

    // Whether p is valid and stays representable in S at this size (see fits_scalar and
    // fits_fixed).
    [[nodiscard]] static bool fits(const Params& p) noexcept {
        if constexpr (kFixed)
            return fits_fixed(p, M);
        else
            return fits_scalar(p, static_cast<double>(std::numeric_limits<S>::max()), M);
    }

    // Forgets everything and takes the given parameters; false (and no change) if invalid.
    bool reset(const Params& p) noexcept {
        if (!fits(p)) return false;
        params_ = p;
        power_.set(p.q);
        d_.fill(Pow{0});
        root_.fill(Link{0});
        colsum_.fill(S{0});
        weight_.fill(p.weighting == Weighting::kNone ? S{1} : S{0});
        negentropy_.fill(S{0});
        term_.fill(S{0});
        marginal_.fill(Acc{0});
        gram_.fill(Acc{0});
        s_ = Scale{1};
        samples_ = 0;
        rejected_ = 0;
        renormalisations_ = 0;
        return true;
    }

    [[nodiscard]] const Params& params() const noexcept { return params_; }
    // Another divergence power from now on (1..kMaxDivergencePower; false and no change
    // otherwise). It only weighs the inputs at prediction time: what was learned stays.
    bool set_divergence_power(int p) noexcept {
        if (!divergence_power_ok(p)) return false;
        params_.divergence_power = p;
        return true;
    }
    // Other learning rates from now on (demonstration, positive and negative reinforcement;
    // false and no change if Params would not be valid with them or the scalar could not hold
    // them). They only weigh lessons still to come: what was learned stays.
    bool set_rates(double gamma, double gamma_positive, double gamma_negative) noexcept {
        Params p = params_;
        p.gamma = gamma, p.gamma_positive = gamma_positive, p.gamma_negative = gamma_negative;
        if (!fits(p)) return false;
        params_ = p;
        return true;
    }
    [[nodiscard]] std::uint64_t samples() const noexcept { return samples_; }
    [[nodiscard]] std::uint64_t rejected() const noexcept { return rejected_; }
    [[nodiscard]] std::uint64_t renormalisations() const noexcept { return renormalisations_; }
    [[nodiscard]] S scale() const noexcept { return S(s_); }
    // The scale in its own format (what model files store).
    [[nodiscard]] Scale raw_scale() const noexcept { return s_; }

    // A demonstration: input v was seen with output code u.
    template <class In, class Out>
    Result update(const In& v, const Out& u) noexcept {
        return accumulate(v, u, params_.gamma);
    }

    // Self-reinforcement (ALGORITHMS.md 4): the learner's own confident action a for input v
    // strengthened like a demonstration, at its own rate (a qHebb update with γ = rate).
    template <class In, class Out>
    Result strengthen(const In& v, const Out& a, double rate) noexcept {
        if (!(rate >= 0 && rate < 1)) return Result::kBadParams;
        return accumulate(v, a, rate);
    }

    // Feedback on the action a just executed for input v: positive strengthens, negative
    // weakens their association (ALGORITHMS.md 4).
    template <class In, class Out>
    Result reinforce(const In& v, const Out& a, bool positive) noexcept {
        if (positive) return accumulate(v, a, params_.gamma_positive);
        if (!check(v, a)) return v.valid ? Result::kRejectedOutput : Result::kRejectedInput;
        const Scale g = num::div<Scale>(Scale(params_.gamma_negative), s_);
        change_columns(v, a, [&](Pow old, Pow p) noexcept {
            const Pow dec = num::mul<Pow>(p, g);
            return old > dec ? old - dec : Pow{0};
        });
        return Result::kOk;
    }

    // û = Σ_j w_j v_j C(:, j) over the active inputs. False (and û = 0) for a refused input.
    // If no active input is specific (all weights 0: with KL weighting, an output that has
    // always been the same), every input votes with weight 1 instead of û being empty.
    template <class In>
    bool predict(const In& v, Output& u) const noexcept {
        return predict(v, u, params_.divergence_power);
    }
    // The same with the divergence raised to another power (1..kMaxDivergencePower) for this
    // prediction only, e.g. the plain divergence where a prior will pick among the modes. False
    // (and û = 0) for a power outside that range as well.
    template <class In>
    bool predict(const In& v, Output& u, int divergence_power) const noexcept {
        return predict(v, u, divergence_power, nullptr);
    }
    // The same, also filling `projection` with what match() needs of v (in the same pass over
    // its columns: the self-assessment of the action then reads none of them again). On false
    // the projection is empty (match() from it is 0).
    template <class In>
    bool predict(const In& v, Output& u, int divergence_power,
                 Projection* projection) const noexcept {
        u.setZero();
        if (projection) *projection = Projection{};
        if (!v.valid || !divergence_power_ok(divergence_power)) return false;
        const LogMarginal lm = log_marginal();
        accumulate_prediction(v, u, true, lm, divergence_power, projection);
        if (params_.weighting != Weighting::kNone && !(u.sum() > S{0}))
            accumulate_prediction(v, u, false, lm, divergence_power, nullptr);
        if (!params_.normalise_columns) u *= power_.root(S(s_));
        if (params_.marginal_power > 0) {
            Acc total{0};
            for (const Acc m : marginal_) total += m;
            if (total > Acc{0})
                for (int k = 0; k < K; ++k) {
                    const S p = num::div<S>(marginal_[static_cast<std::size_t>(k)], total);
                    u(k) = p > S{0} ? u(k) / num::pow(p, static_cast<S>(params_.marginal_power))
                                    : S{0};
                }
        }
        return true;
    }

    // Self-assessment (ALGORITHMS.md 4): how well the observed input matches the input this
    // action is expected with, v̂ = Σ_k a_k C(k, :) / ‖C(k, :)‖; cosine in [0, 1]. The reverse
    // association is read from C itself (its transpose), so it costs no extra memory. It is
    // v̂ · v / (‖v̂‖ ‖v‖) with v̂ · v = Σ_k coef_k t_k, t = C v: the input's part (project(), or
    // a predict() that filled a Projection) is independent of the action.
    template <class In, class Out>
    [[nodiscard]] S match(const In& v, const Out& a) const noexcept {
        return match(project(v), a);
    }
    // t = C v (under the lazy scale) and ‖v‖², for match(); empty for a refused or empty input.
    template <class In>
    [[nodiscard]] Projection project(const In& v) const noexcept {
        Projection p;
        if (!v.valid) return p;
        Projecting acc;
        for (int e = 0; e < v.count; ++e)
            acc.add(v.value[static_cast<std::size_t>(e)],
                    &root_[at(0, v.index[static_cast<std::size_t>(e)])]);
        acc.finish(p, v.count);
        return p;
    }
    // The match of action a with the input projection p was made of.
    template <class Out>
    [[nodiscard]] S match(const Projection& p, const Out& a) const noexcept {
        if (!p.valid || !a.valid || a.count == 0) return S{0};
        std::array<Acc, static_cast<std::size_t>(kRows)> coef{};  // zero in the padding
        for (int o = 0; o < a.count; ++o) {
            const int k = a.index[static_cast<std::size_t>(o)];
            const Acc n = num::sqrt(gram_[static_cast<std::size_t>(k * K + k)]);
            if (n > Acc{0})
                coef[static_cast<std::size_t>(k)] +=
                    num::div<Acc>(a.value[static_cast<std::size_t>(o)], n);
        }
        Acc dot{0};
        if constexpr (kFixed) {
            // K wide products of exact inner sums (rounding every coef · C product would not be).
            for (int k = 0; k < K; ++k)
                dot += num::mul<Acc>(coef[static_cast<std::size_t>(k)],
                                     p.t[static_cast<std::size_t>(k)]);
        } else {
            for (int k = 0; k < K; ++k)
                dot += coef[static_cast<std::size_t>(k)] * p.t[static_cast<std::size_t>(k)];
        }
        Acc hh{0};
        for (int k = 0; k < K; ++k)
            for (int l = 0; l < K; ++l)
                hh += num::mul<Acc>(num::mul<Acc>(coef[static_cast<std::size_t>(k)],
                                                  coef[static_cast<std::size_t>(l)]),
                                    gram_[static_cast<std::size_t>(k * K + l)]);
        if (!(hh > Acc{0}) || !(p.vv > Acc{0})) return S{0};
        const S c = num::div<S>(dot, num::mul<Acc>(num::sqrt(hh), num::sqrt(p.vv)));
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
        return power_.root(S(s_)) * S(root_[at(k, j)]);
    }
    // Σ_j C(k, j) and Σ_j C(k, j) C(l, j), from the caches the prediction and the match read.
    [[nodiscard]] S output_marginal(int k) const noexcept {
        return num::mul<S>(power_.root(S(s_)), marginal_[static_cast<std::size_t>(k)]);
    }
    [[nodiscard]] S output_gram(int k, int l) const noexcept {
        const S r = power_.root(S(s_));
        return num::mul<S>(r * r, gram_[static_cast<std::size_t>(k * K + l)]);
    }
    // The weight input j votes with now (for divergence weighting: against today's marginal).
    [[nodiscard]] S column_weight(int j) const noexcept {
        return S(weight_of(j, log_marginal(), params_.divergence_power));
    }

    // Bytes the linkage takes: D and its root (floating point), the root alone (fixed point);
    // floating point also keeps each root's r log r (not counted here: sizeof tells it all).
    static constexpr std::size_t kLinkageBytes =
        (F::kKeepsPower ? kElements * sizeof(Pow) : 0) + kElements * sizeof(Link);

    // Raw state for model files (column-major, K per column): D in floating point, its root
    // in fixed point (Stored); and the scale.
    [[nodiscard]] const std::array<Stored, kElements>& raw() const noexcept {
        if constexpr (F::kKeepsPower)
            return d_;
        else
            return root_;
    }
    // Replaces the state with the stored elements, scale and sample count (model loading);
    // every cache is rebuilt from them. False (and nothing changed) if p does not fit this
    // learner.
    bool restore(const Params& p, const std::array<Stored, kElements>& d, Scale scale,
                 std::uint64_t samples) noexcept {
        if (!reset(p)) return false;
        if constexpr (F::kKeepsPower)
            d_ = d;
        else
            root_ = d;
        s_ = scale;
        samples_ = samples;
        rebuild();
        return true;
    }

private:
    // log p(y = k), zero in the padding.
    using LogMarginal = std::array<S, static_cast<std::size_t>(kRows)>;

    // log p(y = k) of the current output marginal (0 where it is empty: no column has mass there).
    [[nodiscard]] LogMarginal log_marginal() const noexcept {
        LogMarginal lm{};
        if (params_.weighting != Weighting::kDivergence) return lm;
        Acc total{0};
        for (const Acc m : marginal_) total += m;
        if (!(total > Acc{0})) return lm;
        for (int k = 0; k < K; ++k) {
            const Acc m = marginal_[static_cast<std::size_t>(k)];
            // A share too small for S (fixed point: below 2^-17) is its smallest positive value,
            // not log 0.
            S p = num::div<S>(m, total);
            if (!(p > S{0})) p = std::numeric_limits<S>::min();
            lm[static_cast<std::size_t>(k)] = m > Acc{0} ? num::log(p) : S{0};
        }
        return lm;
    }

    // w_j: 1, κ_j^p (cached), or KL(p_j ‖ marginal)^power with KL = Σ p log p − Σ_k p_k log
    // m_k clamped at 0 (a few multiplications).
    [[nodiscard]] Weight weight_of(int j, const LogMarginal& lm, int power) const noexcept {
        if (params_.weighting != Weighting::kDivergence)
            return Weight(weight_[static_cast<std::size_t>(j)]);
        const S cs = colsum_[static_cast<std::size_t>(j)];
        const Link* col = &root_[at(0, j)];
        Weight kl{0};
        if constexpr (!kPacketPredict) {
            if (!(cs > S{0})) return Weight{0};
            S cross{0};
            for (int k = 0; k < K; ++k) cross += S(col[k]) * lm[static_cast<std::size_t>(k)];
            kl = Weight(negentropy_[static_cast<std::size_t>(j)] - cross / cs);
            if (!(kl > Weight{0})) return Weight{0};
        } else {
            // In whole packets (past the column, the log marginal's padding zeros), and without
            // branches on the data: whether an input is specific (KL > 0) is a coin toss from
            // one column to the next, and a mispredicted branch costs more than the column.
            const S cross =
                (Eigen::Map<const Batch<kRows>>(col) * Eigen::Map<const Batch<kRows>>(lm.data()))
                    .sum();
            const bool filled = cs > S{0};
            kl = negentropy_[static_cast<std::size_t>(j)] - cross / (filled ? cs : S{1});
            kl = filled && kl > S{0} ? kl : S{0};
        }
        Weight w = kl;
        for (int i = 1; i < power; ++i) w *= kl;
        return w;
    }

    // Σ_e w_e C(:, j_e) over columns, in whole packets where the prediction reads them so (what
    // lies past a column is summed into the padding), else element by element in Acc.
    struct ColumnSum {
        struct None {};
        std::conditional_t<kPacketPredict, Batch<kRows>, None> packets;
        std::array<Acc, static_cast<std::size_t>(kPacketPredict ? 0 : K)> sums{};
        ColumnSum() noexcept {
            if constexpr (kPacketPredict) packets.setZero();
        }
        template <class W>
        void add(W w, const Link* col) noexcept {
            if constexpr (kPacketPredict) {
                packets += w * Eigen::Map<const Batch<kRows>>(col);
            } else {
                for (int k = 0; k < K; ++k)
                    sums[static_cast<std::size_t>(k)] += num::mul<Acc>(w, col[k]);
            }
        }
        [[nodiscard]] Acc operator[](int k) const noexcept {
            if constexpr (kPacketPredict)
                return packets(k);
            else
                return sums[static_cast<std::size_t>(k)];
        }
    };
    // t = C v and ‖v‖² for a Projection.
    struct Projecting {
        ColumnSum t;
        Acc vv{0};
        void add(S vj, const Link* col) noexcept {
            vv += num::mul<Acc>(vj, vj);
            t.add(vj, col);
        }
        void finish(Projection& p, int count) const noexcept {
            p.vv = vv;
            p.valid = count > 0;
            for (int k = 0; k < K; ++k) p.t[static_cast<std::size_t>(k)] = t[k];
        }
    };

    // How far ahead of the column it reads the prediction asks for one (the active columns lie
    // scattered over megabytes; a frame's features have just pushed them out of the caches).
    static constexpr int kPredictAheadColumns = 16;

    template <class In>
    void accumulate_prediction(const In& v, Output& u, bool weighted, const LogMarginal& lm,
                               int power, Projection* projection) const noexcept {
        ColumnSum votes;
        Projecting projecting;
        for (int e = 0; e < v.count; ++e) {
            const int j = v.index[static_cast<std::size_t>(e)];
            if constexpr (kPacketPredict) {
                if (e + kPredictAheadColumns < v.count)
                    prefetch_prediction(
                        v.index[static_cast<std::size_t>(e + kPredictAheadColumns)]);
            }
            if (projection) projecting.add(v.value[static_cast<std::size_t>(e)], &root_[at(0, j)]);
            Weight f = num::mul<Weight>(weighted ? weight_of(j, lm, power) : Weight{1},
                                        v.value[static_cast<std::size_t>(e)]);
            if (params_.normalise_columns) {
                const S cs = colsum_[static_cast<std::size_t>(j)];
                if (!(cs > S{0})) continue;
                f = num::div<Weight>(f, cs);
            }
            // A zero vote is skipped element by element, and added in packets (a branch on it
            // would be mispredicted half the time).
            if constexpr (!kPacketPredict) {
                if (f == Weight{0}) continue;
            }
            votes.add(f, &root_[at(0, j)]);
        }
        if (projection) projecting.finish(*projection, v.count);
        std::array<Acc, static_cast<std::size_t>(K)> acc{};
        for (int k = 0; k < K; ++k) acc[static_cast<std::size_t>(k)] = votes[k];
        if constexpr (kFixed) {
            // Block floating point: û · 2^e with its largest element in [1, 2) (the decoders square
            // sums of three channels: they stay far inside q16_16).
            std::uint64_t largest = 0;
            for (const Acc a : acc) largest = std::max(largest, num::fx::magnitude(a.raw()));
            int lead = -1;
            for (std::uint64_t m = largest; m != 0; m >>= 1) ++lead;
            for (int k = 0; k < K; ++k) {
                const Acc a = acc[static_cast<std::size_t>(k)];
                const auto m = num::fx::shift_round(num::fx::U128{0, num::fx::magnitude(a.raw())},
                                                    lead < 0 ? 0 : lead - 16);
                u(k) = S::from_raw(num::fx::saturate<std::int32_t>(a < Acc{0}, m));
            }
        } else {
            for (int k = 0; k < K; ++k) u(k) = acc[static_cast<std::size_t>(k)];
        }
    }

    [[nodiscard]] static constexpr std::size_t at(int k, int j) noexcept {
        return static_cast<std::size_t>(j) * static_cast<std::size_t>(K) +
               static_cast<std::size_t>(k);
    }

    // D(k, j) at flat index i: stored (floating point) or the exact power of the root (fixed).
    [[nodiscard]] Pow power_of(std::size_t i) const noexcept {
        if constexpr (F::kKeepsPower)
            return d_[i];
        else
            return power_.pow_link(root_[i]);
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
        s_ *= Scale(1.0 - rate);
        const Scale inc = num::div<Scale>(Scale(rate), s_);
        change_columns(v, u, [&](Pow old, Pow p) noexcept { return old + num::mul<Pow>(p, inc); });
        ++samples_;
        if (s_ < Scale(params_.renormalise_below)) renormalise();
        return Result::kOk;
    }

    // The Gram matrix's change over one update, summed over the columns it touched and added
    // once at its end (per element it would touch 2K entries). A column c (before the change)
    // changed by δ on the update's outputs k_o: (c+δ)(c+δ)ᵀ - ccᵀ = δcᵀ + cδᵀ + δδᵀ, so row k_o
    // and column k_o both gain P(o, ·) = Σ δ_o c, and G(k_o, k_o') gains R(o, o') = Σ δ_o δ_o'
    // (δ is zero off the outputs). The outputs must be distinct (an encoder's code is). Exact in
    // fixed point (the same integer sums in another order); float rounds them once per update
    // instead of per element, and renormalise() recomputes the matrix exactly. It lives on the
    // stack: N × kRows accumulators (about 2.5 KB at the drive's size, 47 KB for the IK
    // experiment's K = 1296).
    template <class Out>
    static constexpr int Capacity =
        std::remove_cvref_t<Out>::kCapacity < K ? std::remove_cvref_t<Out>::kCapacity : K;
    // N: the most outputs an update has (its code's capacity), so P and R stay small.
    template <int N>
    struct GramDelta {
        std::array<Diff, static_cast<std::size_t>(N)> delta{};  // of the current column, per o
        alignas(16) std::array<Acc, static_cast<std::size_t>(N) * kRows> p{};  // P(o, l)
        std::array<Acc, static_cast<std::size_t>(N) * N> r{};  // R(o, o') = Σ δ_o δ_o'
        std::array<int, static_cast<std::size_t>(N)> index{};
        int n = 0;

        template <class Out>
        explicit GramDelta(const Out& u) noexcept : n(u.count < N ? u.count : N) {
            for (int o = 0; o < n; ++o)
                index[static_cast<std::size_t>(o)] = u.index[static_cast<std::size_t>(o)];
        }
        // Column col, before its outputs change by delta: P and R (the scalar path's; the batched
        // one sums the same over a batch).
        void add_column(const Link* col) noexcept {
            for (int o = 0; o < n; ++o) {
                const Diff d = delta[static_cast<std::size_t>(o)];
                if (d == Diff{0}) continue;  // often, in fixed point
                Acc* row = &p[static_cast<std::size_t>(o * kRows)];
                for (int l = 0; l < K; ++l) row[l] += num::mul<Acc>(d, col[l]);
                for (int o2 = 0; o2 < n; ++o2)
                    r[static_cast<std::size_t>(o * N + o2)] +=
                        num::mul<Acc>(d, delta[static_cast<std::size_t>(o2)]);
            }
        }
        void apply(std::array<Acc, static_cast<std::size_t>(K) * K>& gram) const noexcept {
            for (int o = 0; o < n; ++o) {
                const int k = index[static_cast<std::size_t>(o)];
                const Acc* row = &p[static_cast<std::size_t>(o * kRows)];
                for (int l = 0; l < K; ++l) {
                    gram[static_cast<std::size_t>(k * K + l)] += row[l];
                    gram[static_cast<std::size_t>(l * K + k)] += row[l];
                }
                for (int o2 = 0; o2 < n; ++o2)
                    gram[static_cast<std::size_t>(k * K + index[static_cast<std::size_t>(o2)])] +=
                        r[static_cast<std::size_t>(o * N + o2)];
            }
        }
    };

    // D(k, j) = next(D(k, j), (u_k v_j)^q) for every active input j and output k of code u, and
    // every cache in step: roots, marginal, column sums and statistics, the Gram matrix.
    template <class In, class Out, class Next>
    void change_columns(const In& v, const Out& u, Next next) noexcept {
        GramDelta<Capacity<Out>> gd(u);
        if constexpr (kTracksTerms) {
            // A cos² code's three outputs (every encoder's) with the counts known at compile time.
            bool done = false;
            if constexpr (Capacity<Out> >= 3) {
                if (gd.n == 3) change_columns_batched<3>(v, u, next, gd), done = true;
            }
            if (!done) change_columns_batched<0>(v, u, next, gd);
        } else {
            for (int e = 0; e < v.count; ++e) {
                const int j = v.index[static_cast<std::size_t>(e)];
                const S vj = v.value[static_cast<std::size_t>(e)];
                std::array<Link, static_cast<std::size_t>(Capacity<Out>)> fresh{};
                for (int o = 0; o < gd.n; ++o) {
                    const std::size_t i = at(u.index[static_cast<std::size_t>(o)], j);
                    fresh[static_cast<std::size_t>(o)] = power_.root_link(
                        next(power_of(i),
                             power_.pow_value(S(u.value[static_cast<std::size_t>(o)]) * vj)));
                    gd.delta[static_cast<std::size_t>(o)] =
                        Diff(fresh[static_cast<std::size_t>(o)]) - Diff(root_[i]);
                }
                gd.add_column(&root_[at(0, j)]);
                for (int o = 0; o < gd.n; ++o) {
                    const int k = u.index[static_cast<std::size_t>(o)];
                    root_[at(k, j)] = fresh[static_cast<std::size_t>(o)];
                    marginal_[static_cast<std::size_t>(k)] +=
                        Acc(gd.delta[static_cast<std::size_t>(o)]);
                }
                refresh_column(j);
            }
        }
        gd.apply(gram_);
    }

    // Floating point, a batch of columns at a time, so that the roots, their r log r terms and
    // the columns' log Σ r are whole-array (vectorised) operations: the elements a batch
    // changes (n outputs in each of up to kColumnBatch columns) padded with ones (root 1, log 0).
    static constexpr int kElementBatch = 96, kColumnBatch = 32;

    // Σ of a column's K values, read as whole packets (what lies past it is multiplied by the
    // mask's zeros: it is the next column's values, finite as every root and term is where
    // fits() holds, or the arrays' zero padding).
    [[nodiscard]] S column_sum(const S* col) const noexcept {
        if constexpr (kPad == 0)
            return Eigen::Map<const Batch<kRows>>(col).sum();
        else
            return (Eigen::Map<const Batch<kRows>>(col) *
                    Eigen::Map<const Batch<kRows>, Eigen::Aligned16>(column_mask_.data()))
                .sum();
    }

    // r log r, elementwise (0 where r = 0), by num::log_series: a loop the compiler vectorises
    // for float (log_series is finite at 0 there; a max in the loop would stop the vectoriser).
    template <int N>
    [[nodiscard]] static Batch<N> rlogr(const Batch<N>& r) noexcept {
        Batch<N> t;
        if constexpr (std::is_same_v<S, float>) {
            for (int i = 0; i < N; ++i) t(i) = r(i) * num::log_series(r(i));
        } else {
            constexpr S kTiny = std::numeric_limits<S>::min();  // log 0 would be -inf
            for (int i = 0; i < N; ++i) t(i) = r(i) * num::log_series(std::max(r(i), kTiny));
        }
        return t;
    }

    // A batch holds element (o, c), output o of the batch's column c, at b = o * per + c: the
    // loops over a batch's columns are then contiguous, and vectorise.
    // Used: the code's output count if known at compile time, else 0 (gd.n).
    template <int Used, class In, class Out, class Next, int N>
    void change_columns_batched(const In& v, const Out& u, Next& next, GramDelta<N>& gd) noexcept {
        static_assert(N <= kElementBatch, "an update's outputs must fit one batch");
        const int n = Used > 0 ? Used : gd.n;
        if (n == 0) return;
        const bool divergence = params_.weighting == Weighting::kDivergence;
        constexpr int kPer =
            Used > 0 ? std::min(kColumnBatch, kElementBatch / (Used > 0 ? Used : 1)) : 0;
        const int per = Used > 0 ? kPer : std::min(kColumnBatch, kElementBatch / n);  // columns
        for (int e = 0; e < std::min(v.count, per); ++e)
            prefetch_column(v.index[static_cast<std::size_t>(e)]);
        for (int e0 = 0; e0 < v.count; e0 += per) {
            const int m = std::min(v.count - e0, per);  // columns in this batch
            const auto* cols = &v.index[static_cast<std::size_t>(e0)];
            // The next batch's columns are scattered over megabytes, where no prefetcher guesses.
            for (int e = e0 + per; e < std::min(v.count, e0 + 2 * per); ++e)
                prefetch_column(v.index[static_cast<std::size_t>(e)]);
            // A full batch (every one of a cos² code's) sets every element; others pad.
            const bool padded = m * n < kElementBatch;
            Batch<kElementBatch> x;  // u_k v_j
            if (padded) x.setZero();
            for (int o = 0; o < n; ++o) {
                const S uo = S(u.value[static_cast<std::size_t>(o)]);
                for (int c = 0; c < m; ++c)
                    x(o * per + c) = uo * v.value[static_cast<std::size_t>(e0 + c)];
            }
            const Batch<kElementBatch> p = power_.pow_batch(x);
            // D after the change, and the roots before (padding: 1 and 1, so its change is 0).
            Batch<kElementBatch> fresh, before;
            if (padded) fresh.setOnes(), before.setOnes();
            for (int c = 0; c < m; ++c) {
                const std::size_t column = at(0, cols[c]);
                for (int o = 0, b = c; o < n; ++o, b += per) {
                    const std::size_t i =
                        column + static_cast<std::size_t>(gd.index[static_cast<std::size_t>(o)]);
                    d_[i] = next(d_[i], p(b));
                    fresh(b) = d_[i];
                    before(b) = root_[i];
                }
            }
            const Batch<kElementBatch> roots = power_.root_batch(fresh);
            const Batch<kElementBatch> delta = roots - before;
            Batch<kElementBatch> terms;
            if (divergence) terms = rlogr(roots);
            // The marginal and R from the batch's changes, one output's run at a time.
            if constexpr (Used > 0) {
                for (int o = 0; o < Used; ++o) {
                    const auto d_o = delta.template segment<kPer>(o * kPer);
                    marginal_[static_cast<std::size_t>(gd.index[static_cast<std::size_t>(o)])] +=
                        d_o.sum();
                    for (int o2 = 0; o2 < Used; ++o2)
                        gd.r[static_cast<std::size_t>(o * N + o2)] +=
                            (d_o * delta.template segment<kPer>(o2 * kPer)).sum();
                }
            } else {
                for (int o = 0; o < n; ++o) {
                    const auto d_o = delta.segment(o * per, per);
                    marginal_[static_cast<std::size_t>(gd.index[static_cast<std::size_t>(o)])] +=
                        d_o.sum();
                    for (int o2 = 0; o2 < n; ++o2)
                        gd.r[static_cast<std::size_t>(o * N + o2)] +=
                            (d_o * delta.segment(o2 * per, per)).sum();
                }
            }
            Batch<kColumnBatch> sums, tsums;
            if (m < kColumnBatch) sums.setOnes(), tsums.setZero();
            // P from each column before the change (read once: the stores cannot alias it); a
            // cos² code's three rows are summed over the batch in local accumulators (registers
            // where they fit: K ≤ 16 with SSE or NEON), not read and written back per column.
            const auto store = [&](int c) noexcept {
                Link* col = &root_[at(0, cols[c])];
                S* term = &term_[at(0, cols[c])];
                for (int o = 0, b = c; o < n; ++o, b += per) {
                    const int k = gd.index[static_cast<std::size_t>(o)];
                    col[k] = roots(b);
                    if (divergence) term[k] = terms(b);
                }
            };
            const auto p_row = [&](int o) noexcept {
                return Eigen::Map<Batch<kRows>, Eigen::Aligned16>(
                    &gd.p[static_cast<std::size_t>(o * kRows)]);
            };
            if constexpr (Used == 3) {
                Batch<kRows> p0 = Batch<kRows>::Zero(), p1 = p0, p2 = p0;
                for (int c = 0; c < m; ++c) {
                    const Batch<kRows> old = Eigen::Map<const Batch<kRows>>(&root_[at(0, cols[c])]);
                    p0 += delta(c) * old;
                    p1 += delta(kPer + c) * old;
                    p2 += delta(2 * kPer + c) * old;
                    store(c);
                }
                p_row(0) += p0, p_row(1) += p1, p_row(2) += p2;
            } else {
                for (int c = 0; c < m; ++c) {
                    const Batch<kRows> old = Eigen::Map<const Batch<kRows>>(&root_[at(0, cols[c])]);
                    for (int o = 0; o < n; ++o) p_row(o) += delta(o * per + c) * old;
                    store(c);
                }
            }
            // The sums exactly, from the changed columns (an increment would drift), in a loop of
            // their own: a column's packets read right after its scalar stores would wait for them.
            for (int c = 0; c < m; ++c) {
                const int j = cols[c];
                const S cs = column_sum(&root_[at(0, j)]);
                colsum_[static_cast<std::size_t>(j)] = cs;
                if (!divergence) {
                    refresh_column(j);
                } else if (cs > S{0}) {
                    sums(c) = cs;
                    tsums(c) = column_sum(&term_[at(0, j)]);
                } else {
                    sums(c) = S{1}, tsums(c) = S{0};  // an empty column: Σ p log p = 0
                }
            }
            if (!divergence) continue;
            // Σ p log p = (Σ r log r) / Σ r - log Σ r (≤ 0; rounding clamped).
            Batch<kColumnBatch> h;
            for (int c = 0; c < kColumnBatch; ++c)
                h(c) = std::min(S{0}, tsums(c) / sums(c) - num::log_series(sums(c)));
            for (int c = 0; c < m; ++c) negentropy_[static_cast<std::size_t>(cols[c])] = h(c);
        }
    }

    // Asks for column j's lines of D, the roots, their terms, and its statistics.
    void prefetch_column(int j) const noexcept {
        const std::size_t first = at(0, j), last = at(K - 1, j);
        if constexpr (F::kKeepsPower) {
            __builtin_prefetch(&d_[first], 1);
            __builtin_prefetch(&d_[last], 1);
        }
        __builtin_prefetch(&root_[first], 1);
        __builtin_prefetch(&root_[last], 1);
        if constexpr (kTracksTerms) {
            __builtin_prefetch(&term_[first], 1);
            __builtin_prefetch(&term_[last], 1);
        }
        __builtin_prefetch(&colsum_[static_cast<std::size_t>(j)], 1);
        __builtin_prefetch(&negentropy_[static_cast<std::size_t>(j)], 1);
    }

    // Asks for what the prediction reads of column j: its roots, sum and Σ p log p.
    void prefetch_prediction(int j) const noexcept {
        __builtin_prefetch(&root_[at(0, j)]);
        __builtin_prefetch(
            &root_[at(kRows - 1, j)]);  // the last packet's end (kPad past the last column)
        __builtin_prefetch(&colsum_[static_cast<std::size_t>(j)]);
        __builtin_prefetch(&negentropy_[static_cast<std::size_t>(j)]);
    }

    // After column j changed: its sum exactly (an increment per element would drift), and its
    // coherence weight or Σ p log p, whichever the weighting reads.
    void refresh_column(int j) noexcept {
        const Link* col = &root_[at(0, j)];
        S cs{0};
        if constexpr (kTracksTerms) {
            cs = column_sum(col);  // as the batched update sums it
        } else {
            for (int k = 0; k < K; ++k) cs += S(col[k]);
        }
        colsum_[static_cast<std::size_t>(j)] = cs;
        if (params_.weighting == Weighting::kCoherence) {
            S w{0};
            if (cs > S{0}) {
                // Coherence of the column's strongest 3-channel window.
                int best = 0;
                S best_sum{-1};
                for (int l = 0; l + 2 < K; ++l) {
                    const S sum = S(col[l]) + S(col[l + 1]) + S(col[l + 2]);
                    if (sum > best_sum) best_sum = sum, best = l;
                }
                const S kappa = channels::detail::window_coherence(S(col[best]), S(col[best + 1]),
                                                                   S(col[best + 2]));
                w = num::pow(kappa, static_cast<S>(params_.coherence_power));
            }
            weight_[static_cast<std::size_t>(j)] = w;
        } else if (params_.weighting == Weighting::kDivergence) {
            S h{0};
            if constexpr (kTracksTerms) {
                // Σ p log p = (Σ r log r) / Σ r - log Σ r, from the kept terms: one logarithm
                // per column instead of K.
                if (cs > S{0}) h = column_sum(&term_[at(0, j)]) / cs - num::log_series(cs);
                if (h > S{0}) h = S{0};  // rounding; Σ p log p ≤ 0
            } else if (cs > S{0}) {
                for (int k = 0; k < K; ++k) {
                    const S p = S(col[k]) / cs;
                    if (p > S{0}) h += p * num::log(p);
                }
            }
            negentropy_[static_cast<std::size_t>(j)] = h;
        }
    }

    // Folds the scale back into D (rare) and recomputes every cache from it exactly: the
    // marginal and the Gram matrix were updated by increments, whose rounding drifts in float.
    void renormalise() noexcept {
        if constexpr (F::kKeepsPower) {
            for (Pow& x : d_) x *= s_;
        } else {
            for (std::size_t i = 0; i < kElements; ++i)
                root_[i] = power_.root_link(num::mul<Pow>(power_of(i), s_));
        }
        s_ = Scale{1};
        rebuild();
        ++renormalisations_;
    }

    // terms[i] = r log r of roots[i] for n elements, kElementBatch at a time.
    static void refresh_terms(const Link* roots, S* terms, std::size_t n) noexcept {
        constexpr auto kB = static_cast<std::size_t>(kElementBatch);
        for (std::size_t i0 = 0; i0 < n; i0 += kB) {
            const std::size_t m = std::min(n - i0, kB);
            Batch<kElementBatch> r = Batch<kElementBatch>::Ones();
            for (std::size_t i = 0; i < m; ++i) r(static_cast<Eigen::Index>(i)) = roots[i0 + i];
            const Batch<kElementBatch> t = rlogr(r);
            for (std::size_t i = 0; i < m; ++i) terms[i0 + i] = t(static_cast<Eigen::Index>(i));
        }
    }

    // Recomputes every cache from D (after loading a model, and at each renormalisation).
    void rebuild() noexcept {
        if constexpr (F::kKeepsPower)
            for (std::size_t i = 0; i < kElements; ++i) root_[i] = power_.root(d_[i]);
        if constexpr (kTracksTerms)
            if (params_.weighting == Weighting::kDivergence)
                refresh_terms(root_.data(), term_.data(), kElements);
        marginal_.fill(Acc{0});
        gram_.fill(Acc{0});
        for (int j = 0; j < M; ++j) {
            const Link* col = &root_[at(0, j)];
            for (int k = 0; k < K; ++k) marginal_[static_cast<std::size_t>(k)] += Acc(col[k]);
            for (int k = 0; k < K; ++k) {
                if (col[k] == Link{0}) continue;
                for (int l = k; l < K; ++l)
                    gram_[static_cast<std::size_t>(k * K + l)] += num::mul<Acc>(col[k], col[l]);
            }
            refresh_column(j);
        }
        for (int k = 0; k < K; ++k)
            for (int l = 0; l < k; ++l)
                gram_[static_cast<std::size_t>(k * K + l)] =
                    gram_[static_cast<std::size_t>(l * K + k)];
    }

    Params params_{};
    detail::Power<S> power_{};
    std::array<Pow, F::kKeepsPower ? kElements : 0> d_{};
    std::array<Link, kElements + kPad> root_{};
    std::array<S, static_cast<std::size_t>(M)> colsum_{};
    std::array<S, static_cast<std::size_t>(M)> weight_{};      // 1, or κ^p (coherence)
    std::array<S, static_cast<std::size_t>(M)> negentropy_{};  // Σ p log p (divergence)
    // r log r of each root (floating point, divergence weighting): a column's Σ p log p
    // from them takes one logarithm, not K.
    std::array<S, kTracksTerms ? kElements + kPad : 0> term_{};
    // 1 for a column's K values, 0 for the rest of its last packet (column_sum).
    alignas(16) std::array<S, kTracksTerms ? static_cast<std::size_t>(kRows) : 0> column_mask_ =
        [] {
            std::array<S, kTracksTerms ? static_cast<std::size_t>(kRows) : 0> m{};
            for (std::size_t k = 0; k < m.size(); ++k) m[k] = k < K ? S{1} : S{0};
            return m;
        }();
    std::array<Acc, static_cast<std::size_t>(K)> marginal_{};
    std::array<Acc, static_cast<std::size_t>(K) * K> gram_{};
    Scale s_{1};
    std::uint64_t samples_ = 0;
    std::uint64_t rejected_ = 0;
    std::uint64_t renormalisations_ = 0;
};

}  // namespace solar::learn
