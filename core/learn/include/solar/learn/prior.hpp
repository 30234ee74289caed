// Priors over the output and mode selection under a prior (ALGORITHMS.md 4): the prior picks
// one of the modes the data supports; it never creates or moves one (Selection::weighted, the
// strongest mode of û ⊙ prior itself, is there for callers that want it to lean inside one).
#pragma once

#include <limits>
#include <optional>

#include "solar/channels/channels.hpp"
#include "solar/channels/decoder_2d.hpp"

namespace solar::learn {

// A bump towards `value` with a width (both in output units), never exactly zero.
template <channels::Layout L>
[[nodiscard]] channels::Dense<typename L::Scalar, L::kChannels> prior_towards(
    const L& layout, typename L::Scalar value, typename L::Scalar width) noexcept {
    using S = typename L::Scalar;
    channels::Dense<S, L::kChannels> p;
    for (int k = 0; k < L::kChannels; ++k) {
        const S d = (layout.value(S(k)) - value) / width;
        p(k) = num::exp(-S{0.5} * d * d) + static_cast<S>(1e-3);
    }
    return p;
}

// Favours one side of the range: values below `edge` (low = true) or above it.
template <channels::Layout L>
[[nodiscard]] channels::Dense<typename L::Scalar, L::kChannels> prior_side(
    const L& layout, bool low, typename L::Scalar edge, typename L::Scalar softness) noexcept {
    using S = typename L::Scalar;
    channels::Dense<S, L::kChannels> p;
    for (int k = 0; k < L::kChannels; ++k) {
        const S d = (layout.value(S(k)) - edge) / softness;
        p(k) = S{1} / (S{1} + num::exp(low ? d : -d)) + static_cast<S>(1e-3);
    }
    return p;
}

// Stay close to the previous command.
template <channels::Layout L>
[[nodiscard]] channels::Dense<typename L::Scalar, L::kChannels> prior_previous(
    const L& layout, typename L::Scalar previous, typename L::Scalar width) noexcept {
    return prior_towards(layout, previous, width);
}

template <num::Real S, int N>
struct Selection {
    channels::Modes<S, N> modes;  // the modes of the prediction itself
    int chosen = -1;              // index into modes, -1 if there is none
    // With a prior: the strongest mode of û ⊙ prior itself. Where the data's modes merge (two
    // fork branches a little apart), its value leans to the prior's side of the merged mode.
    std::optional<channels::Mode<S>> weighted;
    [[nodiscard]] bool ok() const noexcept { return chosen >= 0; }
    [[nodiscard]] const channels::Mode<S>& mode() const noexcept {
        return modes[chosen < 0 ? 0 : chosen];
    }
};

// Decodes the prediction's modes; with a prior, the one the prior weights most is chosen
// (found by decoding û ⊙ prior and taking the data mode nearest to its strongest mode),
// and its value is the data's own, not shifted by the prior.
template <int N, channels::Layout L, class Derived>
[[nodiscard]] Selection<typename L::Scalar, N> select_mode(
    const L& layout, const Eigen::MatrixBase<Derived>& u,
    const channels::Dense<typename L::Scalar, L::kChannels>* prior = nullptr) noexcept {
    using S = typename L::Scalar;
    Selection<S, N> sel;
    sel.modes = channels::decode_local<N>(layout, u);
    if (sel.modes.empty()) return sel;
    sel.chosen = 0;
    if (!prior) return sel;
    const channels::Dense<S, L::kChannels> weighted = u.cwiseProduct(*prior);
    const auto pm = channels::decode_local<1>(layout, weighted);
    if (pm.empty()) return sel;
    sel.weighted = pm.strongest();
    S best = std::numeric_limits<S>::max();
    for (int i = 0; i < sel.modes.count; ++i) {
        const S d =
            channels::detail::position_distance<L>(sel.modes[i].position, pm.strongest().position);
        if (d < best) best = d, sel.chosen = i;
    }
    return sel;
}

template <num::Real S, int N>
struct Selection2 {
    channels::Modes2<S, N> modes;  // the modes of the prediction itself
    int chosen = -1;
    [[nodiscard]] bool ok() const noexcept { return chosen >= 0; }
    [[nodiscard]] const channels::Mode2<S>& mode() const noexcept {
        return modes[chosen < 0 ? 0 : chosen];
    }
};

// select_mode for a joint output of two dimensions (e.g. two joint angles, or steering x
// throttle): the prior picks the data mode nearest to the strongest mode of û ⊙ prior.
template <int N, channels::Layout L1, channels::Layout L2, class Derived,
          class Prior = typename Derived::PlainObject>
[[nodiscard]] Selection2<typename L1::Scalar, N> select_mode_2d(
    const L1& l1, const L2& l2, const Eigen::MatrixBase<Derived>& u,
    const Prior* prior = nullptr) noexcept {
    using S = typename L1::Scalar;
    Selection2<S, N> sel;
    sel.modes = channels::decode_local_2d<N>(l1, l2, u);
    if (sel.modes.empty()) return sel;
    sel.chosen = 0;
    if (!prior) return sel;
    const auto pm = channels::decode_local_2d<1>(l1, l2, u.cwiseProduct(*prior));
    if (pm.empty()) return sel;
    S best = std::numeric_limits<S>::max();
    for (int i = 0; i < sel.modes.count; ++i) {
        const S d =
            channels::detail::position_distance<L1>(sel.modes[i].position1, pm[0].position1) +
            channels::detail::position_distance<L2>(sel.modes[i].position2, pm[0].position2);
        if (d < best) best = d, sel.chosen = i;
    }
    return sel;
}

}  // namespace solar::learn
