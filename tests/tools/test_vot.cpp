// VOT's supervised protocol (tools/solar/vot.hpp) with a scripted tracker: failures counted at
// overlaps of 0, the restart 5 frames later on the true box, the first 10 frames of every start
// left out of the accuracy, the overlaps per frame.
#include <gtest/gtest.h>

#include <set>

#include "solar/vot.hpp"

namespace solar::cli::test {
namespace {

// Each frame carries its index in its first pixel. The scripted tracker answers the true box
// moved 10 px to the right (overlap 0.6 for a 40 px box), or nothing (a failure) on the frames
// in `fail`, and records where it was started.
class Scripted final : public AnyTracker {
public:
    Scripted(const Sequence& s, std::set<int> fail) : s_(s), fail_(std::move(fail)) {}
    bool init(const cv::Mat& bgr, const cv::Mat&, const cv::Rect2f& box) override {
        starts.push_back(index(bgr));
        start_boxes.push_back(box);
        return true;
    }
    cv::Rect2f update(const cv::Mat& bgr, const cv::Mat&) override {
        const int f = index(bgr);
        if (fail_.count(f)) return {};
        cv::Rect2f b = s_.truth[static_cast<std::size_t>(f)];
        b.x += 10;
        return b;
    }
    std::vector<int> starts;
    std::vector<cv::Rect2f> start_boxes;

private:
    static int index(const cv::Mat& m) { return m.at<cv::Vec3b>(0, 0)[0]; }
    const Sequence& s_;
    std::set<int> fail_;
};

TEST(VotProtocol, FailuresRestartFiveFramesLaterAndTheFirstTenFramesOfEveryStartAreLeftOut) {
    Sequence s;
    for (int f = 0; f < 60; ++f) {
        s.frames.emplace_back(4, 4, CV_8UC3, cv::Scalar::all(f));
        s.truth.emplace_back(10.3f + float(f), 20.6f, 40.f, 40.f);
    }
    const std::vector<cv::Mat> rgb = s.frames;
    Scripted t(s, {20, 50});
    const SupervisedRun run = run_supervised(t, s, rgb);
    EXPECT_EQ(run.failures, 2);
    EXPECT_EQ(run.frames, 60);
    // Started at 0, 5 frames after the failure at 20, and after the one at 50.
    EXPECT_EQ(t.starts, (std::vector<int>{0, 25, 55}));
    // On the true box rounded to whole pixels.
    EXPECT_EQ(t.start_boxes[0], cv::Rect2f(10, 21, 40, 40));
    // Not tracked: the start frames and the four skipped after each failure.
    for (const int f : {0, 21, 22, 23, 24, 25, 51, 52, 53, 54, 55})
        EXPECT_EQ(run.overlaps[static_cast<std::size_t>(f)], -1.f) << f;
    EXPECT_EQ(run.overlaps[20], 0.f);
    EXPECT_EQ(run.overlaps[50], 0.f);
    EXPECT_NEAR(run.overlaps[30], 30.f * 40.f / (50.f * 40.f), 1e-5f);
    // Counted: frames 10..19 of the first start and 35..49 of the second; none of 56..59, under
    // ten frames from the third start.
    EXPECT_EQ(run.counted, 10 + 15);
    EXPECT_NEAR(run.accuracy, 0.6, 1e-5);
    EXPECT_EQ(run.updates, 20 + 25 + 4);
}

}  // namespace
}  // namespace solar::cli::test
