// Dense qHebb reference for tests only: the update rule written as directly as the equation,
// C ← ((1-γ) C^q + γ (u vᵀ)^q)^(1/q), over every element, in double.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <complex>
#include <utility>
#include <vector>

namespace solar::learn::test {

struct DenseQHebb {
    Eigen::MatrixXd c;  // K x M
    double q, gamma;

    DenseQHebb(int k, int m, double q_in, double gamma_in)
        : c(Eigen::MatrixXd::Zero(k, m)), q(q_in), gamma(gamma_in) {}

    using Sparse = std::vector<std::pair<int, double>>;

    static Eigen::VectorXd dense(const Sparse& s, int n) {
        Eigen::VectorXd d = Eigen::VectorXd::Zero(n);
        for (const auto& [i, v] : s) d(i) += v;
        return d;
    }
    void update(const Sparse& v, const Sparse& u) {
        const Eigen::MatrixXd uv =
            dense(u, static_cast<int>(c.rows())) * dense(v, static_cast<int>(c.cols())).transpose();
        c = ((1 - gamma) * c.array().pow(q) + gamma * uv.array().pow(q)).pow(1 / q).matrix();
    }
    // û = C v (no weighting).
    [[nodiscard]] Eigen::VectorXd predict(const Sparse& v) const {
        return c * dense(v, static_cast<int>(c.cols()));
    }

    // KL(C(:, j) / ΣC(:, j) ‖ p(y)), p(y) ∝ Σ_j C(:, j): written out from the definition.
    [[nodiscard]] double divergence(int j) const {
        const Eigen::VectorXd marginal = c.rowwise().sum() / c.sum();
        const double cs = c.col(j).sum();
        double kl = 0;
        if (!(cs > 0)) return 0;
        for (int k = 0; k < c.rows(); ++k) {
            const double p = c(k, j) / cs;
            if (p > 0) kl += p * std::log(p / marginal(k));
        }
        return kl;
    }
    // κ^power of the column's strongest 3-channel window (κ = (2|z|)² of the normalised window).
    [[nodiscard]] double coherence(int j, double power) const {
        const Eigen::VectorXd col = c.col(j);
        int best = 0;
        for (int l = 1; l + 2 < col.size(); ++l)
            if (col.segment(l, 3).sum() > col.segment(best, 3).sum()) best = l;
        const double sum = col.segment(best, 3).sum();
        if (!(sum > 0)) return 0;
        const std::complex<double> z = col(best) + col(best + 1) * std::polar(1.0, 2 * M_PI / 3) +
                                       col(best + 2) * std::polar(1.0, 4 * M_PI / 3);
        return std::pow(std::min(1.0, 4 * std::norm(z) / (sum * sum)), power);
    }
    // û = Σ_j w_j v_j C(:, j) with the given per-column weight; if every weight of the active
    // inputs is 0, all of them vote with weight 1.
    template <class WeightOf>
    [[nodiscard]] Eigen::VectorXd predict_weighted(const Sparse& v, WeightOf weight_of) const {
        Eigen::VectorXd u = Eigen::VectorXd::Zero(c.rows());
        for (const auto& [j, x] : v) u += weight_of(j) * x * c.col(j);
        return u.sum() > 0 ? u : predict(v);
    }
};

}  // namespace solar::learn::test
