// How `solar bench peers` scores a steering prediction (issue [8]): on a multimodal frame valid
// when within 0.1 (stick units) of any right value, on the others by its error against the
// person's stick. A frame is multimodal where its right values part by more than twice that,
// so that their average is right for none; a marked frame whose values lie closer (the fork
// still ahead of the pursuit point, an obstacle with room on one side only) is scored unimodal.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <span>

namespace solar::cli {

inline constexpr float kValidWithinStick = 0.1f;

// A test frame: the person's stick and, from its segment record, the right values (count 0: none).
struct ScoredFrame {
    float stick = 0;
    int kind = 0;  // 0 none, 1 a fork ahead, 2 an obstacle ahead
    int count = 0;
    std::array<float, 3> valid{};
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

}  // namespace solar::cli
