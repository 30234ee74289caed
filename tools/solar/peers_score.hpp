// How `solar bench peers` scores a steering prediction (issue [8]): on a multimodal frame valid
// when within 0.1 (stick units) of any right value, on the others by its error against the
// person's stick. A frame is multimodal where its right values part by more than twice that,
// so that their average is right for none; a marked frame whose values lie closer (the fork
// still ahead of the pursuit point, an obstacle with room on one side only) is scored unimodal.
// The multimodal frames come in passes (a fork approach, an obstacle pass: a few to some 80
// frames that succeed or fail together), so their share's uncertainty is bootstrapped over
// passes.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <random>
#include <span>
#include <vector>

namespace solar::cli {

inline constexpr float kValidWithinStick = 0.1f;

// A test frame: the person's stick and, from its segment record, the right values (count 0: none).
struct ScoredFrame {
    float stick = 0;
    int kind = 0;  // 0 none, 1 a fork ahead, 2 an obstacle ahead
    int count = 0;
    std::array<float, 3> valid{};
    int log = 0;  // the test log it comes from: a pass never spans two
};

[[nodiscard]] inline bool multimodal(const ScoredFrame& f) {
    if (f.kind == 0 || f.count < 2) return false;
    const auto* first = f.valid.data();
    const auto [lo, hi] = std::minmax_element(first, first + f.count);
    return *hi - *lo > 2 * kValidWithinStick;
}
[[nodiscard]] inline bool valid(const ScoredFrame& f, float prediction) {
    for (int i = 0; i < f.count; ++i)
        if (std::abs(prediction - f.valid[static_cast<std::size_t>(i)]) <= kValidWithinStick)
            return true;
    return false;
}

struct Score {
    double unimodal_rmse = 0, multimodal_valid = 0, fork_valid = 0, obstacle_valid = 0;
    std::size_t unimodal = 0, multimodal = 0, fork = 0, obstacle = 0;
};

// Frames and their predictions, in the same order.
[[nodiscard]] inline Score score(std::span<const ScoredFrame> frames,
                                 std::span<const float> predictions) {
    Score s;
    double se = 0, ok = 0, ok_fork = 0, ok_obstacle = 0;
    for (std::size_t i = 0; i < frames.size() && i < predictions.size(); ++i) {
        const ScoredFrame& f = frames[i];
        const float p = predictions[i];
        if (!multimodal(f)) {
            se += static_cast<double>((p - f.stick) * (p - f.stick));
            ++s.unimodal;
            continue;
        }
        const bool v = valid(f, p);
        ++s.multimodal, ok += v ? 1 : 0;
        if (f.kind == 1) ++s.fork, ok_fork += v ? 1 : 0;
        if (f.kind == 2) ++s.obstacle, ok_obstacle += v ? 1 : 0;
    }
    auto share = [](double n, std::size_t of) { return of ? n / static_cast<double>(of) : 0.0; };
    s.unimodal_rmse = s.unimodal ? std::sqrt(se / static_cast<double>(s.unimodal)) : 0;
    s.multimodal_valid = share(ok, s.multimodal);
    s.fork_valid = share(ok_fork, s.fork);
    s.obstacle_valid = share(ok_obstacle, s.obstacle);
    return s;
}

// The multimodal frames' passes: each a run of consecutive multimodal frames of one test log,
// as their indices into `frames`.
[[nodiscard]] inline std::vector<std::vector<std::size_t>> passes(
    std::span<const ScoredFrame> frames) {
    std::vector<std::vector<std::size_t>> out;
    bool open = false;
    for (std::size_t i = 0; i < frames.size(); ++i) {
        if (!multimodal(frames[i])) {
            open = false;
            continue;
        }
        if (!open || frames[i].log != frames[i - 1].log) out.emplace_back();
        out.back().push_back(i);
        open = true;
    }
    return out;
}

struct Interval {
    double lo = 0, hi = 0;
};

// A percentile bootstrap over passes: `resamples` draws of as many passes as there are, with
// replacement, each giving the mean of value_of(frame) over the drawn passes' frames (their
// pooled share, as score() pools). The central `level` of the draws (0.9: the 5th to the 95th
// percentile). value_of is 1 or 0 for one method's valid share, or the difference of two
// methods' (-1, 0, 1) for a paired comparison on the same draws (the same seed and passes give
// the same draws). None without passes, without resamples or for a level outside 0..1.
template <class ValueOf>
[[nodiscard]] std::optional<Interval> bootstrap_over_passes(
    const std::vector<std::vector<std::size_t>>& by_pass, ValueOf value_of, int resamples = 2000,
    std::uint64_t seed = 1, double level = 0.9) {
    if (by_pass.empty() || resamples < 1 || !(level >= 0 && level <= 1)) return std::nullopt;
    std::vector<double> sum(by_pass.size(), 0.0);  // each pass's values summed, once
    for (std::size_t b = 0; b < by_pass.size(); ++b)
        for (const std::size_t i : by_pass[b]) sum[b] += value_of(i);
    std::mt19937_64 rng(seed);
    std::vector<double> draws(static_cast<std::size_t>(resamples));
    for (double& d : draws) {
        double v = 0, n = 0;
        for (std::size_t k = 0; k < by_pass.size(); ++k) {
            const std::size_t b = static_cast<std::size_t>(rng() % by_pass.size());
            v += sum[b], n += static_cast<double>(by_pass[b].size());
        }
        d = v / n;
    }
    std::sort(draws.begin(), draws.end());
    const double tail = (1 - level) / 2 * static_cast<double>(resamples - 1);
    const auto at = [&](double pos) { return draws[static_cast<std::size_t>(std::lround(pos))]; };
    return Interval{at(tail), at(static_cast<double>(resamples - 1) - tail)};
}

}  // namespace solar::cli
