// VOT's supervised protocol for `solar bench track`: a tracker under test (ours or OpenCV's)
// behind one interface, run over a sequence with ground truth, re-initialised after failures.
#pragma once

#include <chrono>
#include <opencv2/core.hpp>
#include <solar/track/df_tracker.hpp>
#include <vector>

#include "track_sequences.hpp"

namespace solar::cli {

// One tracker under test. `bgr` for OpenCV's trackers, `rgb` for ours (as a camera delivers
// it); both the same frame. A tracker that cannot start or throws reports an empty box.
class AnyTracker {
public:
    virtual ~AnyTracker() = default;
    virtual bool init(const cv::Mat& bgr, const cv::Mat& rgb, const cv::Rect2f& box) = 0;
    virtual cv::Rect2f update(const cv::Mat& bgr, const cv::Mat& rgb) = 0;
};

inline float overlap(const cv::Rect2f& a, const cv::Rect2f& b) {
    return track::iou({a.x, a.y, a.width, a.height}, {b.x, b.y, b.width, b.height});
}

inline constexpr int kReinitAfter = 5;  // frames skipped after a failure [VOT]
// Frames from an initialisation (it included) left out of the accuracy, after every one, the
// first too [VOT's toolkit: supervised accuracy masks [init, init + 10)].
inline constexpr int kBurnIn = 10;

struct SupervisedRun {
    double accuracy = 0;          // mean overlap over the frames counted
    int counted = 0;              // frames in the accuracy
    int failures = 0;             // overlaps of 0 (each followed by a re-initialisation)
    int frames = 0;               // the sequence's frames
    int updates = 0;              // frames tracked
    double seconds = 0;           // in update() alone
    std::vector<float> overlaps;  // per frame, -1 where not tracking (init, skipped)
};

// Starts `t` on the first frame's true box; a frame whose overlap is 0 is a failure, and the
// tracker starts again on the true box 5 frames later. Every tracker gets the true box rounded
// to whole pixels (what OpenCV's trackers take).
inline SupervisedRun run_supervised(AnyTracker& t, const Sequence& s,
                                    const std::vector<cv::Mat>& rgb) {
    SupervisedRun r;
    r.frames = static_cast<int>(s.frames.size());
    r.overlaps.assign(s.frames.size(), -1.f);
    const int n = r.frames;
    int start = 0;
    double sum = 0;
    while (start < n) {
        const auto uf = static_cast<std::size_t>(start);
        const cv::Rect whole(s.truth[uf]);
        t.init(s.frames[uf], rgb[uf], cv::Rect2f(whole));
        int f = start + 1;
        for (; f < n; ++f) {
            const auto u = static_cast<std::size_t>(f);
            const auto t0 = std::chrono::steady_clock::now();
            const cv::Rect2f box = t.update(s.frames[u], rgb[u]);
            r.seconds +=
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            ++r.updates;
            const float o = overlap(box, s.truth[u]);
            r.overlaps[u] = o;
            if (!(o > 0)) {
                ++r.failures;
                break;
            }
            if (f - start >= kBurnIn) {
                sum += double(o);
                ++r.counted;
            }
        }
        if (f >= n) break;
        start = f + kReinitAfter;
    }
    r.accuracy = r.counted ? sum / r.counted : 0;
    return r;
}

}  // namespace solar::cli
