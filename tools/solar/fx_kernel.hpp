// What `solar fxcompare` and its instruction-count program `solar-fx-kernel` share: the float and
// fixed-point steering learners of the drive configuration, and the file of lesson frames the one
// writes and the other replays under callgrind.
#pragma once

#include <array>
#include <cstdint>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "drive/config.hpp"

namespace solar::cli::fx {

namespace cfg = solar::drive::config;
using Fixed = num::q16_16;
using FloatFeatures = cfg::FeaturesOf<float>;
using FixedFeatures = cfg::FeaturesOf<Fixed>;
using FloatLearner = learn::QHebb<cfg::kInputs, cfg::kSteerChannels, float>;
using FixedLearner = learn::QHebb<cfg::kInputs, cfg::kSteerChannels, Fixed>;

using FloatLayout = channels::LinearLayout<float, cfg::kSteerChannels>;
using FixedLayout = channels::LinearLayout<Fixed, cfg::kSteerChannels>;
inline const channels::Encoder<channels::Cos2Basis, FloatLayout> kFloatEnc{
    FloatLayout{cfg::kSteerLo, cfg::kSteerHi}};
inline const channels::Encoder<channels::Cos2Basis, FixedLayout> kFixedEnc{
    FixedLayout{Fixed{cfg::kSteerLo}, Fixed{cfg::kSteerHi}}};

// A lesson's steering code, as the learners take it.
using FloatCode = decltype(learn::output_from<float, cfg::kSteerChannels>(kFloatEnc.encode(0.f)));
using FixedCode =
    decltype(learn::output_from<Fixed, cfg::kSteerChannels>(kFixedEnc.encode(Fixed{0})));

// The drive's steering parameters; fixed point folds the lazy scale back below 1/128 instead of
// 1e-12 (fits_fixed: q16_16 must hold 1/s).
inline bool reset_learners(FloatLearner& f, FixedLearner& q) {
    learn::Params fixed = cfg::learner_params();
    fixed.renormalise_below = FixedLearner::default_params().renormalise_below;
    return f.reset(cfg::learner_params()) && q.reset(fixed);
}

// A lesson's frame kept for the instruction counts.
struct KeptFrame {
    int width = 0, height = 0, channels = 0, roi_top_row = 0;
    float target = 0;
    std::vector<std::uint8_t> pixels;  // tightly packed rows
    [[nodiscard]] features::ImageView view() const {
        return {pixels.data(), width, height, width * channels, channels};
    }
};

// frames.bin: "SFXK", a uint32 count, then per frame width, height, channels, ROI top row (int)
// and the target steering (float), then its pixels (native byte order: one machine writes and
// reads it).
inline constexpr std::array<char, 4> kKernelMagic{'S', 'F', 'X', 'K'};

inline bool write_kernel_frames(const std::string& path, const std::vector<KeptFrame>& frames) {
    std::ofstream f(path, std::ios::binary);
    const auto put = [&](const auto& v) { f.write(reinterpret_cast<const char*>(&v), sizeof v); };
    f.write(kKernelMagic.data(), kKernelMagic.size());
    put(static_cast<std::uint32_t>(frames.size()));
    for (const KeptFrame& k : frames) {
        put(k.width), put(k.height), put(k.channels), put(k.roi_top_row), put(k.target);
        f.write(reinterpret_cast<const char*>(k.pixels.data()),
                static_cast<std::streamsize>(k.pixels.size()));
    }
    return static_cast<bool>(f);
}

inline std::optional<std::vector<KeptFrame>> read_kernel_frames(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::array<char, 4> magic{};
    std::uint32_t n = 0;
    const auto get = [&](auto& v) { f.read(reinterpret_cast<char*>(&v), sizeof v); };
    f.read(magic.data(), magic.size());
    get(n);
    if (!f || magic != kKernelMagic || n > 10000) return std::nullopt;
    std::vector<KeptFrame> frames(n);
    for (KeptFrame& k : frames) {
        get(k.width), get(k.height), get(k.channels), get(k.roi_top_row), get(k.target);
        if (!f || k.width <= 0 || k.height <= 0 || k.width > 8192 || k.height > 8192 ||
            k.channels < 1 || k.channels > 3)
            return std::nullopt;
        k.pixels.resize(static_cast<std::size_t>(k.width) * static_cast<std::size_t>(k.height) *
                        static_cast<std::size_t>(k.channels));
        f.read(reinterpret_cast<char*>(k.pixels.data()),
               static_cast<std::streamsize>(k.pixels.size()));
        if (!f) return std::nullopt;
    }
    return frames;
}

}  // namespace solar::cli::fx
