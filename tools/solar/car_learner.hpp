// The drive app's learner as the car runs it on a frame, for the offline tools: features,
// then the steering the car would take (qHebb modes, the strongest chosen without a route
// prior, refined by the local regression; drive() adds the throttle and the self-assessment
// from the steering prediction's projection, as the drive loop's predict does), then, for a lesson,
// the person's sticks learned.
#pragma once

#include <algorithm>
#include <optional>

#include "drive/brain.hpp"
#include "drive/config.hpp"
#include "solar/features/road_features.hpp"

namespace solar::cli {

class CarLearner {
public:
    explicit CarLearner(drive::Brain& brain) noexcept : b_(brain) { b_.reset(); }
    // An empty model again (a car that has learnt nothing).
    void forget() noexcept { b_.reset(); }

    // Features of the frame; false when it gives none (no steering, no lesson from it).
    bool see(const features::ImageView& frame, int roi_top_row) noexcept {
        if (!b_.features.compute(frame, roi_top_row)) return false;
        b_.thumb_to_float();
        return true;
    }
    // The steering (-1..1) the car would take from the last frame seen, if it has any.
    [[nodiscard]] std::optional<float> steer() noexcept {
        channels::Dense<float, kSteer> u;
        if (!b_.steer.predict(b_.features.input, u, b_.steer.params().divergence_power,
                              &projection_))
            return std::nullopt;
        const auto sel = learn::select_mode<drive::config::kModes>(steer_enc_.layout(), u);
        if (!sel.ok()) return std::nullopt;
        return std::clamp(b_.regression.refine(sel.mode(), u, b_.thumb(), sel.mode().value), -1.f,
                          1.f);
    }
    // A lesson from the last frame seen: the person's sticks (steer -1..1, throttle 0..1).
    void learn(float stick_steer, float stick_throttle) noexcept {
        const float target = std::clamp(stick_steer, -1.f, 1.f);
        const auto uo = learn::output_from<float, kSteer>(steer_enc_.encode(target));
        b_.steer.update(b_.features.input, uo);
        b_.throttle.update(b_.features.input,
                           learn::output_from<float, drive::config::kThrottleChannels>(
                               throttle_enc_.encode(std::clamp(stick_throttle, 0.f, 1.f))));
        b_.regression.train(b_.thumb(), target, uo);
    }
    // All the car predicts from the last frame seen: the steering (returned), the throttle and
    // the self-assessment of the steering (throttle(), match()).
    [[nodiscard]] std::optional<float> drive() noexcept {
        const std::optional<float> s = steer();
        if (!s) return s;
        channels::Dense<float, drive::config::kThrottleChannels> ut;
        if (b_.throttle.predict(b_.features.input, ut)) {
            const auto ts = learn::select_mode<1>(throttle_enc_.layout(), ut);
            if (ts.ok()) throttle_ = std::clamp(static_cast<float>(ts.mode().value), 0.f, 1.f);
        }
        match_ =
            b_.steer.match(projection_, learn::output_from<float, kSteer>(steer_enc_.encode(*s)));
        return s;
    }
    [[nodiscard]] float throttle() const noexcept { return throttle_; }
    [[nodiscard]] float match() const noexcept { return match_; }
    [[nodiscard]] drive::Brain& brain() noexcept { return b_; }

private:
    static constexpr int kSteer = drive::config::kSteerChannels;
    drive::Brain& b_;
    float throttle_ = 0, match_ = 0;
    drive::config::SteerLearner::Projection projection_{};  // steer()'s, for drive()'s match
    channels::Encoder<channels::Cos2Basis, drive::config::SteerLayout> steer_enc_{
        drive::config::SteerLayout(drive::config::kSteerLo, drive::config::kSteerHi)};
    channels::Encoder<channels::Cos2Basis, drive::config::ThrottleLayout> throttle_enc_{
        drive::config::ThrottleLayout(drive::config::kThrottleLo, drive::config::kThrottleHi)};
};

}  // namespace solar::cli
