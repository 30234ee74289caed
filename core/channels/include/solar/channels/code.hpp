// Sparse and dense channel codes, and joint (outer-product) codes of 2 and 3 dimensions.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>

#include "solar/channels/status.hpp"
#include "solar/numeric/fixed_eigen.hpp"
#include "solar/numeric/math.hpp"

namespace solar::channels {

template <num::Real S, int N>
using Dense = Eigen::Matrix<S, N, 1>;

// A 1-D code as it travels: the first active channel and the 3 weights that follow it
// (wrapping past N-1 to 0 on a modular layout). All-zero weights mean "not encoded".
template <num::Real S, int N>
struct SparseCode {
    using Scalar = S;
    static constexpr int kChannels = N;
    static constexpr int kActive = 3;

    int first = 0;
    std::array<S, static_cast<std::size_t>(kActive)> weight{};
    Input status = Input::kNotFinite;

    [[nodiscard]] static constexpr int wrap_index(int i) noexcept { return i >= N ? i - N : i; }
    [[nodiscard]] constexpr int index(int k) const noexcept { return wrap_index(first + k); }
    [[nodiscard]] constexpr bool empty() const noexcept {
        return weight[0] == S{0} && weight[1] == S{0} && weight[2] == S{0};
    }
};

// A joint code of D dimensions: the 3^D non-zero entries of the outer product of D 1-D
// codes, with their flat indices into the N1*N2*... dense vector (first dimension fastest).
template <num::Real S, int Total, int Active>
struct JointCode {
    using Scalar = S;
    static constexpr int kChannels = Total;
    static constexpr int kActive = Active;

    std::array<int, static_cast<std::size_t>(Active)> idx{};
    std::array<S, static_cast<std::size_t>(Active)> weight{};
    Input status = Input::kNotFinite;

    [[nodiscard]] constexpr int index(int k) const noexcept {
        return idx[static_cast<std::size_t>(k)];
    }
    [[nodiscard]] constexpr bool empty() const noexcept {
        for (const S w : weight)
            if (w != S{0}) return false;
        return true;
    }
};

namespace detail {
// The first status that is not kOk, so a joint code reports what went wrong in any factor.
constexpr Input worst(Input a, Input b) noexcept {
    return a != Input::kOk ? a : b;
}
}  // namespace detail

// Adds scale * code to a dense vector; touches only the active entries.
template <class Code, class Derived>
void accumulate(Eigen::MatrixBase<Derived>& dense, const Code& code,
                typename Code::Scalar scale = typename Code::Scalar{1}) noexcept {
    static_assert(Derived::SizeAtCompileTime == Code::kChannels, "dense size must match code");
    for (int k = 0; k < Code::kActive; ++k)
        dense(code.index(k)) += scale * code.weight[static_cast<std::size_t>(k)];
}

template <class Code>
[[nodiscard]] Dense<typename Code::Scalar, Code::kChannels> to_dense(const Code& code) noexcept {
    Dense<typename Code::Scalar, Code::kChannels> d = decltype(d)::Zero();
    accumulate(d, code);
    return d;
}

// Outer product of two 1-D codes, index = i1 + N1 * i2.
template <num::Real S, int N1, int N2>
[[nodiscard]] constexpr JointCode<S, N1 * N2, 9> joint(const SparseCode<S, N1>& a,
                                                       const SparseCode<S, N2>& b) noexcept {
    JointCode<S, N1 * N2, 9> j;
    j.status = detail::worst(a.status, b.status);
    std::size_t n = 0;
    for (int k2 = 0; k2 < 3; ++k2)
        for (int k1 = 0; k1 < 3; ++k1, ++n) {
            j.idx[n] = a.index(k1) + N1 * b.index(k2);
            j.weight[n] =
                a.weight[static_cast<std::size_t>(k1)] * b.weight[static_cast<std::size_t>(k2)];
        }
    return j;
}

// Outer product of three 1-D codes, index = i1 + N1 * (i2 + N2 * i3).
template <num::Real S, int N1, int N2, int N3>
[[nodiscard]] constexpr JointCode<S, N1 * N2 * N3, 27> joint(const SparseCode<S, N1>& a,
                                                             const SparseCode<S, N2>& b,
                                                             const SparseCode<S, N3>& c) noexcept {
    JointCode<S, N1 * N2 * N3, 27> j;
    j.status = detail::worst(detail::worst(a.status, b.status), c.status);
    const auto ab = joint(a, b);
    std::size_t n = 0;
    for (int k3 = 0; k3 < 3; ++k3)
        for (std::size_t kab = 0; kab < 9; ++kab, ++n) {
            j.idx[n] = ab.idx[kab] + N1 * N2 * c.index(k3);
            j.weight[n] = ab.weight[kab] * c.weight[static_cast<std::size_t>(k3)];
        }
    return j;
}

}  // namespace solar::channels
