// Encodes scalars into sparse or dense channel codes for a given basis and layout.
#pragma once

#include "solar/channels/basis.hpp"
#include "solar/channels/code.hpp"
#include "solar/channels/layout.hpp"

namespace solar::channels {

// Bad input, by construction never encoded as if it were valid:
// - NaN, +-infinity, or an invalid layout: empty code (all weights 0), status says why;
// - finite but out of range: with OutOfRange::kClamp (default) the nearest end of the
//   range is encoded and status is kBelowRange/kAboveRange; with kReject the code is
//   empty and status says the same. Modular layouts have no out-of-range values.
template <class BasisT, Layout L>
class Encoder {
public:
    using Scalar = typename L::Scalar;
    using Code = SparseCode<Scalar, L::kChannels>;
    static constexpr int kChannels = L::kChannels;

    constexpr Encoder(L layout, BasisT basis = {}, OutOfRange policy = OutOfRange::kClamp) noexcept
        : layout_(layout), basis_(basis), policy_(policy) {}

    [[nodiscard]] const L& layout() const noexcept { return layout_; }
    [[nodiscard]] const BasisT& basis() const noexcept { return basis_; }
    [[nodiscard]] OutOfRange policy() const noexcept { return policy_; }

    [[nodiscard]] Code encode(Scalar x) const noexcept {
        const Position<Scalar> p = layout_.position(x);
        Code code;
        code.status = p.status;
        const bool out_of_range = p.status == Input::kBelowRange || p.status == Input::kAboveRange;
        if (p.status == Input::kOk || (out_of_range && policy_ == OutOfRange::kClamp))
            place(p.t, code);
        return code;
    }

    [[nodiscard]] Dense<Scalar, kChannels> encode_dense(Scalar x) const noexcept {
        return to_dense(encode(x));
    }

    // The 3 weights around channel position t (t already inside the layout's range).
    void place(Scalar t, Code& code) const noexcept {
        int i = num::round_to_int(t);
        if constexpr (L::kCyclic) {
            const Scalar d = t - Scalar(i);
            code.first = (i - 1 + kChannels) % kChannels;
            code.weight = weights(d);
        } else {
            i = i < 1 ? 1 : (i > kChannels - 2 ? kChannels - 2 : i);
            const Scalar d = t - Scalar(i);
            code.first = i - 1;
            code.weight = weights(d);
        }
    }

private:
    // The basis at d + 1, d and d - 1: at once where the basis can (|d| < 1/2: all but the clamped
    // ends of a linear layout, and half-way between two centres, where the third is exactly 0).
    [[nodiscard]] std::array<Scalar, 3> weights(Scalar d) const noexcept {
        if constexpr (requires { basis_.template triple<Scalar>(d); }) {
            if (num::abs(d) < Scalar{0.5}) return basis_.template triple<Scalar>(d);
        }
        return {basis_(d + Scalar{1}), basis_(d), basis_(d - Scalar{1})};
    }

    L layout_;
    BasisT basis_;
    OutOfRange policy_;
};

}  // namespace solar::channels
