// Channel basis functions: cos² (the thesis' choice), quadratic B-spline and Gaussian.
#pragma once

#include <algorithm>
#include <array>
#include <string_view>
#include <type_traits>

#include "solar/numeric/math.hpp"

namespace solar::channels {

// Every basis here activates 3 adjacent channels; `d` is the distance from a channel
// centre in channel spacings. `mass` is the sum of the 3 channel values for one encoded
// value (constant for cos² and B-spline), used to express evidence in samples.

// cos²(πd/3) on |d| < 3/2: sum 3/2 and sum of squares 9/8 for every value.
struct Cos2Basis {
    static constexpr std::string_view kName = "cos2";

    template <num::Real S>
    [[nodiscard]] S operator()(S d) const noexcept {
        if (!(num::abs(d) < S{1.5})) return S{0};
        const S c = num::cos(num::kPi<S> * d / S{3});
        return c * c;
    }
    template <num::Real S>
    [[nodiscard]] S derivative(S d) const noexcept {
        if (!(num::abs(d) < S{1.5})) return S{0};
        return -(num::kPi<S> / S{3}) * num::sin(S{2} * num::kPi<S> * d / S{3});
    }
    template <num::Real S>
    [[nodiscard]] S mass() const noexcept {
        return S{1.5};
    }
    // The values at d + 1, d and d - 1 (a value's three channels), for |d| ≤ 1/2. In floating
    // point from one cosine and one sine (θ = 2πd/3: cos²(π(d ± 1)/3) = (1 + cos(θ ± 2π/3)) / 2;
    // in float by their series, which this small range needs few terms of),
    // clamped at 0 where rounding would dip below it at |d ± 1| = 3/2 (the outer two cancel near
    // there: exact to about 1e-7 absolute in float, not relative); fixed point evaluates each.
    template <num::Real S>
    [[nodiscard]] std::array<S, 3> triple(S d) const noexcept {
        if constexpr (std::is_floating_point_v<S>) {
            const S theta = S{2} * num::kPi<S> * d / S{3};
            S c{0}, sn{0};
            if constexpr (std::is_same_v<S, float>) {
                // |θ| < π/3: the Taylor series to θ^10 and θ^11 (truncation below 4e-9).
                const float t2 = theta * theta;
                c = 1.f + t2 * (-1.f / 2 +
                                t2 * (1.f / 24 + t2 * (-1.f / 720 + t2 * (1.f / 40320 +
                                                                          t2 * (-1.f / 3628800)))));
                sn = theta *
                     (1.f +
                      t2 * (-1.f / 6 +
                            t2 * (1.f / 120 + t2 * (-1.f / 5040 + t2 * (1.f / 362880 +
                                                                        t2 * (-1.f / 39916800))))));
            } else {
                c = num::cos(theta), sn = num::sin(theta);
            }
            const S a = S{-0.5} * c;
            const S b = static_cast<S>(0.8660254037844386) * sn;  // √3/2 sin θ
            const S half{0.5};
            return {std::max(S{0}, (S{1} + a - b) * half), (S{1} + c) * half,
                    std::max(S{0}, (S{1} + a + b) * half)};
        } else {
            return {(*this)(d + S{1}), (*this)(d), (*this)(d - S{1})};
        }
    }
};

// Quadratic B-spline: sum 1, sum of squares depends on the value (hence decoding bias).
struct BSpline2Basis {
    static constexpr std::string_view kName = "bspline";

    template <num::Real S>
    [[nodiscard]] S operator()(S d) const noexcept {
        const S a = num::abs(d);
        if (a < S{0.5}) return S{0.75} - a * a;
        if (a < S{1.5}) return S{0.5} * (S{1.5} - a) * (S{1.5} - a);
        return S{0};
    }
    template <num::Real S>
    [[nodiscard]] S derivative(S d) const noexcept {
        const S a = num::abs(d);
        const S sign = d < S{0} ? S{-1} : S{1};
        if (a < S{0.5}) return S{-2} * d;
        if (a < S{1.5}) return -sign * (S{1.5} - a);
        return S{0};
    }
    template <num::Real S>
    [[nodiscard]] S mass() const noexcept {
        return S{1};
    }
};

// Gaussian exp(-d²/2σ²) truncated to the 3 nearest channels. The default σ = 0.65
// spacings matches cos² at d = ±0.5 to within 2 %, so the two compare like for like.
struct GaussianBasis {
    static constexpr std::string_view kName = "gaussian";
    double sigma = 0.65;  // in channel spacings

    template <num::Real S>
    [[nodiscard]] S operator()(S d) const noexcept {
        if (!(num::abs(d) < S{1.5})) return S{0};
        const S s = static_cast<S>(sigma);
        return num::exp(-d * d / (S{2} * s * s));
    }
    template <num::Real S>
    [[nodiscard]] S derivative(S d) const noexcept {
        const S s = static_cast<S>(sigma);
        return -d / (s * s) * (*this)(d);
    }
    // Mass of a value at a channel centre; it varies by a few percent with the value.
    template <num::Real S>
    [[nodiscard]] S mass() const noexcept {
        return (*this)(S{0}) + S{2} * (*this)(S{1});
    }
};

template <class B>
concept Basis = requires(const B b, double d) {
    { b(d) } -> std::same_as<double>;
    { b.derivative(d) } -> std::same_as<double>;
    { b.template mass<double>() } -> std::same_as<double>;
    B::kName;
};

}  // namespace solar::channels
