// The memory side of the learner's hot paths: the bytes a qHebb update and prediction touch
// (whole 64-byte cache lines, as the memory system moves them), and a STREAM-like copy and
// triad over a working set of the same size, to compare their bandwidth with in one run.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace solar::bench {

inline constexpr std::size_t kLineBytes = 64;

// Cache lines read and written (written lines are read first: a store fills its line).
struct Traffic {
    std::size_t read_lines = 0, written_lines = 0;
    [[nodiscard]] double bytes() const noexcept {
        return static_cast<double>((read_lines + written_lines) * kLineBytes);
    }
};

// The distinct lines of a set of byte ranges [first, last) within one array.
class LineSet {
public:
    void add(std::size_t first_byte, std::size_t last_byte) {
        for (std::size_t l = first_byte / kLineBytes; l <= (last_byte - 1) / kLineBytes; ++l)
            lines_.push_back(l);
    }
    [[nodiscard]] std::size_t count() {
        std::sort(lines_.begin(), lines_.end());
        return static_cast<std::size_t>(std::unique(lines_.begin(), lines_.end()) - lines_.begin());
    }

private:
    std::vector<std::size_t> lines_;
};

// The learner's layout (core/learn/qhebb.hpp, floating point, divergence weighting): per input
// column j, K elements of D, of their roots and of the roots' r log r terms (column-major; the
// count assumes each array starts on a line), and one column sum and one Σ p log p per column.
template <int K, class Scalar, class Input, class Output>
Traffic qhebb_update_traffic(const Input& v, const Output& u) {
    constexpr std::size_t e = sizeof(Scalar), col = K * e;
    LineSet d_read, d_written, roots_read, roots_written, terms_read, terms_written, per_column,
        input;
    for (int i = 0; i < v.count; ++i) {
        const auto j = static_cast<std::size_t>(v.index[static_cast<std::size_t>(i)]);
        roots_read.add(j * col, (j + 1) * col);  // the column sum and the Gram products
        terms_read.add(j * col, (j + 1) * col);  // the column's Σ r log r
        for (int o = 0; o < u.count; ++o) {      // the elements the update changes
            const auto k = static_cast<std::size_t>(u.index[static_cast<std::size_t>(o)]);
            const std::size_t first = j * col + k * e, last = first + e;
            d_read.add(first, last);
            d_written.add(first, last);
            roots_written.add(first, last);
            terms_written.add(first, last);
        }
        const auto n = static_cast<std::size_t>(i);
        per_column.add(j * e, (j + 1) * e);
        input.add(n * 8, (n + 1) * 8);
    }
    Traffic t;
    const std::size_t sums = per_column.count();
    t.read_lines =
        d_read.count() + roots_read.count() + terms_read.count() + 2 * sums + input.count();
    t.written_lines = d_written.count() + roots_written.count() + terms_written.count() + 2 * sums;
    return t;
}

// A prediction reads each active column's K roots, its sum and its Σ p log p.
template <int K, class Scalar, class Input>
Traffic qhebb_predict_traffic(const Input& v) {
    constexpr std::size_t e = sizeof(Scalar), col = K * e;
    LineSet roots, per_column, input;
    for (int i = 0; i < v.count; ++i) {
        const auto j = static_cast<std::size_t>(v.index[static_cast<std::size_t>(i)]);
        roots.add(j * col, (j + 1) * col);
        per_column.add(j * e, (j + 1) * e);
        const auto n = static_cast<std::size_t>(i);
        input.add(n * 8, (n + 1) * 8);
    }
    Traffic t;
    t.read_lines = roots.count() + 2 * per_column.count() + input.count();
    return t;
}

// A hot path timed one call at a time: its best call (as STREAM reports the best of its passes)
// and its mean, as bandwidth over the bytes a call touches.
struct CallTimes {
    double best_s = 1e30, total_s = 0;
    std::size_t calls = 0;
    template <class Call>
    void time(Call&& call) {
        const auto t0 = std::chrono::steady_clock::now();
        call();
        const double s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        best_s = std::min(best_s, s), total_s += s, ++calls;
    }
    [[nodiscard]] double best_gbps(double bytes) const noexcept { return bytes / best_s / 1e9; }
    [[nodiscard]] double mean_gbps(double bytes) const noexcept {
        return bytes * static_cast<double>(calls) / total_s / 1e9;
    }
};

// STREAM's copy (a = b) and triad (a = b + s c) over float arrays that together take
// `working_set_bytes`; bytes counted as STREAM counts them (each array element read or
// written once per pass). The best of `passes` timed passes, in GB/s. Eigen's whole-array
// expressions vectorise them (the compiler's -O2 would leave the triad scalar).
enum class Stream { kCopy, kTriad };
inline double stream_gbps(Stream kind, std::size_t working_set_bytes, int passes = 200) {
    const std::size_t arrays = kind == Stream::kCopy ? 2 : 3;
    const std::size_t n = std::max<std::size_t>(working_set_bytes / (sizeof(float) * arrays), 16);
    std::vector<float> a(n, 0.f), b(n, 1.f), c(n, 2.f);
    const float s = 3.f;
    double best_s = 1e30;
    for (int p = 0; p < passes; ++p) {
        const auto t0 = std::chrono::steady_clock::now();
        const auto m = static_cast<Eigen::Index>(n);
        Eigen::Map<Eigen::ArrayXf> av(a.data(), m);
        const Eigen::Map<const Eigen::ArrayXf> bv(b.data(), m), cv(c.data(), m);
        if (kind == Stream::kCopy)
            av = bv;
        else
            av = bv + s * cv;
        const auto t1 = std::chrono::steady_clock::now();
        // Keeps the pass: the next one reads what this one wrote.
        const auto pass = static_cast<std::size_t>(p);
        b[pass % n] = a[(pass * 7) % n];
        best_s = std::min(best_s, std::chrono::duration<double>(t1 - t0).count());
    }
    return static_cast<double>(n * sizeof(float) * arrays) / best_s / 1e9;
}

}  // namespace solar::bench
