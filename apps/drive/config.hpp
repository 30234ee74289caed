// The drive app's compile-time configuration: image features, channel counts, learner types
// and their parameters. The whole learner is `sizeof(drive::Brain)` (see brain.hpp).
#pragma once

#include "solar/channels/channels.hpp"
#include "solar/features/road_features.hpp"
#include "solar/learn/learn.hpp"

namespace solar::drive::config {

// The learners' scalar, a compile-time choice: float, or fixed point (q16_16 with the linkage in
// 16 bits, core/numeric) where the build defines SOLAR_FIXED_LEARNER (solar-drive-fixed on
// host_sim and linux_car). The features are computed in it too; the self-assessment's
// histograms, the local regressions and telemetry are float either way (Scalar).
#if defined(SOLAR_FIXED_LEARNER)
using LearnerScalar = num::q16_16;
#else
using LearnerScalar = float;
#endif
using Scalar = float;
inline constexpr bool kFixedLearner = num::is_fixed_v<LearnerScalar>;

// Features: the road below the horizon as a 32 x 16 grid; each cell's gain-normalised luma,
// excess green and red-blue chromaticity coded in 7 channels each (the chroma planes need an
// RGB camera; shadows do not change them). The local regressions read the 16 x 8 excess-green
// thumbnail (ALGORITHMS.md 5; measured in solar-drive runs, see the README).
inline constexpr int kGridW = 32, kGridH = 16, kPixelChannels = 7;
// A cell's code leaves out its channels at or below this and tapers those up to twice it
// (RoadFeatures::kCodeFloor, in thousandths; 0 keeps every channel, the features before
// 2026-12-25). Measured with `solar bench peers` and `solar-drive --suite` against 0 (README,
// "Against the peers").
inline constexpr int kCodeFloorThousandths = 50;  // 0.05
template <num::Real S>
using FeaturesOf = features::RoadFeatures<kGridW, kGridH, kPixelChannels, true, true, false, false,
                                          S, kCodeFloorThousandths>;
using Features = FeaturesOf<LearnerScalar>;
inline constexpr int kInputs = Features::kInputs;
inline constexpr int kRowsBelowHorizon = 2;  // the region starts this far below the horizon

// Outputs: steering over the normalised stick range -1..1 (1 = full left), throttle 0..1.
inline constexpr int kSteerChannels = 15;
inline constexpr int kThrottleChannels = 9;
inline constexpr int kModes = 3;  // modes decoded per prediction (e.g. the two fork branches)
using SteerLayout = channels::LinearLayout<LearnerScalar, kSteerChannels>;
using ThrottleLayout = channels::LinearLayout<LearnerScalar, kThrottleChannels>;
using FloatSteerLayout = channels::LinearLayout<Scalar, kSteerChannels>;  // the regressions'
inline constexpr Scalar kSteerLo = -1, kSteerHi = 1, kThrottleLo = 0, kThrottleHi = 1;
[[nodiscard]] inline SteerLayout steer_layout() noexcept {
    return {LearnerScalar(kSteerLo), LearnerScalar(kSteerHi)};
}
[[nodiscard]] inline ThrottleLayout throttle_layout() noexcept {
    return {LearnerScalar(kThrottleLo), LearnerScalar(kThrottleHi)};
}

using SteerLearner = learn::QHebb<kInputs, kSteerChannels, LearnerScalar>;
using ThrottleLearner = learn::QHebb<kInputs, kThrottleChannels, LearnerScalar>;
using SteerRegression = learn::LocalRegression<kSteerChannels, Features::kRegressors, Scalar>;
using Thumb = SteerRegression::Features;  // what the regressions read: the thumbnail, in float

// qHebb: q 4 keeps the modes apart; gamma 0.002 remembers about 500 frames (17 s at 30 fps)
// per linkage element; KL weighting lets the road's edges outvote the uniform grass. Its cube
// (divergence_power 3) lets the few cells where an obstacle or the verge shows outvote the
// hundreds that look as they always do (solar-drive runs, README: obstacles_straight 55 -> 1
// interventions, pave_sand 28 -> 0, the obstacle course 15 -> 4). At a fork the cube leaves
// one weak mode, on the side the car has drifted to (the trunk's cells outvote the split's
// two-way ones; seed 1: 2 interventions, 1 s off-road), so where a route prior picks among
// the modes the steering votes with the plain divergence (kPriorDivergencePower): seeds 1-7
// take 0 interventions. That is any route prior, straight on included, for as long as the
// navigator keeps it set (a prior left set loses the cube's obstacle passing), and teach
// frames under a prior give the self-assessment's histograms the plain vote's coherence.
inline constexpr int kPriorDivergencePower = 1;
[[nodiscard]] constexpr learn::Params learner_params() noexcept {
    learn::Params p;
    p.q = 4;
    // A lesson's share of C^q halves after ln 2 / γ further lessons: 347 (12 s of teaching at
    // 30 frames a second). 0.0005 for the steering as well: person_grass in band on three
    // seeds, but the shipped obstacle's seed 2 16 -> 22 interventions (README).
    p.gamma = 0.002;
    p.gamma_positive = 0.01;
    p.gamma_negative = 0.02;
    p.weighting = learn::Weighting::kDivergence;
    p.divergence_power = 3;
    // Measured in solar-drive runs with the plain divergence (not yet again with the cube;
    // after the first 300 taught frames the relative thresholds apply instead): on familiar
    // road the match stays above 0.95 and the chosen mode's coherence above 0.02 (a fork's
    // two modes make it low by themselves); under unfamiliar light the match falls to 0.7-0.9.
    p.match_low = 0.9;
    p.coherence_low = 0.01;
    // Sure enough to learn from its own steering (when self-reinforcement is on): the median
    // match on a familiar loop is 0.99 and the median coherence 0.23 (obstacle: 0.96 / 0.03;
    // measured with the plain divergence too).
    p.match_high = 0.98;
    p.coherence_high = 0.15;
    // Fixed point folds the lazy scale back below 1/128 (q16_16 must hold 1/s: fits_fixed).
    if constexpr (kFixedLearner) p.renormalise_below = 1.0 / 128;
    return p;
}
// Self-assessment relative to experience (learn::Familiarity), over the last ~1,000 frames the
// person drove once the learner had 300 lessons: the flag is up where the mismatch (1 - match)
// is 2 x what 5 % of them exceeded, or the coherence 1/3 of what 5 % undercut; lost (the
// failsafe after 1 s) at 3 x that mismatch. (1/2 of the coherence with the cubed divergence:
// bend entries, where the vote is one broad plateau, flagged narrow 10.9 % of the time; at
// 1/3 3.2 %.) Never
// stricter than match_low and coherence_low above (which apply alone until then) and never laxer
// than the floors below. Measured in solar-drive --suite runs (README): the match on taught road is
// 0.90-0.999 depending on the ground and the camera, so 0.9 stood the car still on photographed
// ground; stricter-than-absolute thresholds caught more take-overs but changed the
// fork-without-priors runs (seed 2: 2 -> 9 interventions), so they are capped.
[[nodiscard]] constexpr learn::FamiliarityParams familiarity_params() noexcept {
    learn::FamiliarityParams p;
    p.share = 0.05;
    p.flag_factor = 2.0;
    p.lost_factor = 3.0;
    p.coherence_factor = 3.0;
    p.flag_floor = 0.87;
    p.lost_floor = 0.85;
    p.coherence_floor = 5e-4;
    p.forget = 1e-3;
    p.min_lessons = 300;
    return p;
}
static_assert(familiarity_params().valid());
// Throttle: KL weighting as the steering, never cubed: the few frames the person slowed in (a
// take-over) then outvote the rest and stand the car still (the fork, seed 1: one lap in
// 900 s, measured). While the speed has been constant every column is the output marginal, no
// input is specific and all vote alike (QHebb::predict).
// Its lessons' share of C^q halves after 1,386 further ones (γ 0.0005, 46 s at 30 frames a second):
// the slow moments (sharp corners, obstacles, take-overs) are few and far apart. At the
// steering's 0.002 the car drove person_grass's sharp corners at 0.85-0.9 m/s where the person
// had slowed to 0.12-0.4 (86-96 % in band on three seeds; at 0.0005 97.9-98.3 %).
[[nodiscard]] constexpr learn::Params throttle_params() noexcept {
    learn::Params p = learner_params();
    p.divergence_power = 1;
    p.gamma = 0.0005;
    return p;
}
static_assert(learner_params().valid() && throttle_params().valid());
// The local regressions (RLS per steering channel): the coefficients may drift by DRIFT x the
// prior variance per lesson (a random walk), so a changed road or light matters within a few
// thousand lessons of a channel, not after as long as the car was taught; a channel with little
// training defers to the association by n / (n + 20). They are saved with the models.
[[nodiscard]] constexpr learn::RegressionParams<Scalar> regression_params() noexcept {
    learn::RegressionParams<Scalar> p;
    p.drift = 1e-6f;
    p.prior_variance = 10;  // initial P = 10 I
    p.shrink_weight = 20;
    return p;
}

}  // namespace solar::drive::config
