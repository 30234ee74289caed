// The microcontroller's learner: sized for a Cortex-M3 with 64 KB of RAM in fixed point; the
// soft-float build (a compile-time choice: SOLAR_MCU_FIXED) is the comparison, 54 KB of learner.
#pragma once

#include "solar/channels/channels.hpp"
#include "solar/learn/learn.hpp"

namespace solar::mcu {

#if defined(SOLAR_MCU_FIXED)
using Scalar = num::q16_16;
inline constexpr const char* kScalarName = "fixed q16_16 (uq2_14 linkage)";
#else
using Scalar = float;
inline constexpr const char* kScalarName = "soft float";
#endif

// An 8 x 8 grid of luma cells below the horizon, 7 channels each (448 inputs, 192 active), and
// the steering in 9 channels: the linkage is 448 x 9 elements, 8 KB in fixed point and 32 KB in
// float (D and its root; float also keeps each root's r log r, 16 KB more).
inline constexpr int kCells = 64, kCellChannels = 7;
inline constexpr int kInputs = kCells * kCellChannels;
inline constexpr int kSteerChannels = 9;
using Learner = learn::QHebb<kInputs, kSteerChannels, Scalar>;
using Input = learn::SparseInput<Scalar, kInputs, kCells * 3>;
using CellLayout = channels::LinearLayout<Scalar, kCellChannels>;
using SteerLayout = channels::LinearLayout<Scalar, kSteerChannels>;

// The drive's parameters (q 4, KL weighting) at a microcontroller's pace: γ 0.01 (~100 lessons
// remembered); fixed point folds the lazy scale back below 1/128 (fits_fixed).
[[nodiscard]] constexpr learn::Params params() noexcept {
    learn::Params p;
    p.q = 4;
    p.gamma = 0.01;
    p.weighting = learn::Weighting::kDivergence;
    p.renormalise_below = 1.0 / 128;
    return p;
}

}  // namespace solar::mcu
