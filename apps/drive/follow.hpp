// Person following by a tracked box (issue [9]): core/track's distribution-field tracker keeps
// the person's box in every frame, its size too; where the box is (its centre's column) and how
// tall it is (the person's distance) are channel-coded jointly and associated with the person's
// sticks by qHebb, as the road follower associates its image features. The car steers by it
// while the box is trusted and has been taught since the tracker started. What it learned lives
// as long as the program (it is not saved with the model: a reboot starts it untaught).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <solar/learn/learn.hpp>
#include <solar/track/df_tracker.hpp>
#include <string_view>

#include "drive/config.hpp"

namespace solar::drive {

struct FollowSettings {
    bool enabled = false;
    // Where the person stands in the first frame after the car is armed (pixels; the car
    // builder sets it where a person a few metres ahead appears: README "Following a person").
    track::Box start_box;
    // The tracker's distance (0 .. 2) above which the person is lost: from then on the car
    // steers by the road learner as without the tracker, and the box is neither taught nor
    // trusted again until the car is armed anew (the person in the start box). On the person
    // it measured 0.02-0.2 in host_sim, 0.4-0.6 as it lost them.
    float lost_distance = 0.3f;

    [[nodiscard]] constexpr std::string_view error() const noexcept {
        if (!enabled) return {};
        if (!start_box.valid() || !(start_box.w >= 4 && start_box.h >= 4))
            return "the follow start box needs a finite corner and a size of at least 4 x 4";
        if (!(lost_distance > 0 && lost_distance <= 2))
            return "the follow lost distance must be in (0, 2]";
        return {};
    }
};

class Follower {
public:
    static constexpr int kColumnChannels = 15, kSizeChannels = 9;
    static constexpr int kInputs = kColumnChannels * kSizeChannels;
    static constexpr float kScaleStep = 0.04f;  // the tracker tries ±4 % each frame
    // Lessons since the tracker started before the box steers: a box started on whatever stands
    // there now is not driven by what the person did with another one (about 1 s of teaching).
    static constexpr std::uint64_t kLessonsBeforeSteering = 30;
    using Tracker = track::DfTracker<>;
    using SteerLearner = learn::QHebb<kInputs, config::kSteerChannels, float>;
    using ThrottleLearner = learn::QHebb<kInputs, config::kThrottleChannels, float>;

    Follower() noexcept {
        track::TrackParams p;
        p.scale_step = kScaleStep;  // a person comes closer and goes away
        (void)tracker_.set_params(p);
        reset();
    }

    // Forgets the box and what it learned (a new person, a new session).
    void reset() noexcept {
        learn::Params p;
        p.q = 4;
        p.gamma =
            0.01f;  // a lesson's share halves after 69 more: the person's habits of the moment
        p.weighting = learn::Weighting::kNone;  // one joint code a frame: nothing to outvote
        (void)steer_.reset(p);
        (void)throttle_.reset(p);
        started_ = trusted_ = lost_ = false;
        lessons_ = lessons_since_start_ = 0;
    }

    [[nodiscard]] bool started() const noexcept { return started_; }
    // Lost since the start: the tracker's distance went above the lost distance once.
    [[nodiscard]] bool lost() const noexcept { return lost_; }
    // Disarmed: the next armed frame starts again from the start box.
    void stop() noexcept { started_ = trusted_ = lost_ = false; }
    // This frame's box is where the person is (tracked, closer than the lost distance).
    [[nodiscard]] bool trusted() const noexcept { return trusted_; }
    [[nodiscard]] const track::TrackResult& last() const noexcept { return last_; }
    [[nodiscard]] const Tracker& tracker() const noexcept { return tracker_; }

    // The first frame: the person is in `box`.
    bool start(const features::ImageView& frame, const FollowSettings& s) noexcept {
        started_ = tracker_.init(frame, s.start_box) == track::TrackStatus::kOk;
        trusted_ = started_;
        lost_ = false;
        last_ = {};
        last_.box = s.start_box;
        lessons_since_start_ = 0;
        if (started_) code(frame, s.start_box);
        return started_;
    }

    // Every later frame: tracks the box and codes where it is. False: not trusted.
    bool observe(const features::ImageView& frame, const FollowSettings& s) noexcept {
        trusted_ = false;
        if (!started_ || lost_) return false;
        last_ = tracker_.track(frame);
        if (!last_.ok()) return false;
        if (!(last_.distance <= s.lost_distance)) {
            lost_ = true;
            return false;
        }
        code(frame, last_.box);
        trusted_ = input_.valid;
        return trusted_;
    }

    // A lesson: the person's sticks for this frame's box (only where it is trusted).
    void learn(double stick_steer, double stick_throttle) noexcept {
        if (!trusted_) return;
        const auto us = learn::output_from<float, config::kSteerChannels>(
            steer_enc_.encode(static_cast<float>(stick_steer)));
        const auto ut = learn::output_from<float, config::kThrottleChannels>(
            throttle_enc_.encode(static_cast<float>(stick_throttle)));
        (void)steer_.update(input_, us);
        (void)throttle_.update(input_, ut);
        ++lessons_;
        ++lessons_since_start_;
    }

    // What the person did with the box there: false when it is not trusted, or not taught since
    // the tracker started, or nothing was taught for a box there.
    bool predict(float& steer, float& throttle) const noexcept {
        if (!trusted_ || lessons_since_start_ < kLessonsBeforeSteering) return false;
        channels::Dense<float, config::kSteerChannels> u;
        channels::Dense<float, config::kThrottleChannels> ut;
        if (!steer_.predict(input_, u) || !throttle_.predict(input_, ut)) return false;
        const auto s = learn::select_mode<1>(steer_enc_.layout(), u);
        const auto t = learn::select_mode<1>(throttle_enc_.layout(), ut);
        if (!s.ok() || !t.ok()) return false;
        steer = std::clamp(static_cast<float>(s.mode().value), config::kSteerLo, config::kSteerHi);
        throttle = std::clamp(static_cast<float>(t.mode().value), 0.f, 1.f);
        return true;
    }
    [[nodiscard]] std::uint64_t lessons() const noexcept { return lessons_; }

private:
    // The box's centre column over the frame's width and its height over the frame's, jointly.
    void code(const features::ImageView& frame, const track::Box& b) noexcept {
        const channels::Encoder<channels::Cos2Basis, channels::LinearLayout<float, kColumnChannels>>
            column({0.f, static_cast<float>(frame.width)});
        const channels::Encoder<channels::Cos2Basis, channels::LinearLayout<float, kSizeChannels>>
            size({0.f, static_cast<float>(frame.height)});
        input_.clear();
        input_.add(channels::joint(column.encode(b.cx()), size.encode(b.h)), 0);
    }

    Tracker tracker_;  // 1.2 MB: keep the Follower in static storage
    SteerLearner steer_;
    ThrottleLearner throttle_;
    learn::SparseInput<float, kInputs, 9> input_;
    channels::Encoder<channels::Cos2Basis, channels::LinearLayout<float, config::kSteerChannels>>
        steer_enc_{{config::kSteerLo, config::kSteerHi}};
    channels::Encoder<channels::Cos2Basis, channels::LinearLayout<float, config::kThrottleChannels>>
        throttle_enc_{{config::kThrottleLo, config::kThrottleHi}};
    track::TrackResult last_;
    std::uint64_t lessons_ = 0, lessons_since_start_ = 0;
    bool started_ = false, trusted_ = false, lost_ = false;
};

}  // namespace solar::drive
