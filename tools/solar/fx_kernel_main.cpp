// solar-fx-kernel FRAMES: what `solar fxcompare` counts instructions on under callgrind: per
// kept lesson frame, as the car does it, the features, the prediction and the update, in float
// and in fixed point. A program of its own that links core alone, so that valgrind runs none of
// OpenCV's libraries (their start-up code can use instructions valgrind does not know).
#include <iostream>

#include "fx_kernel.hpp"

namespace fx = solar::cli::fx;

namespace {

// Static storage, as on the car.
fx::FloatFeatures g_float_features;
fx::FixedFeatures g_fixed_features;
fx::FloatLearner g_float;
fx::FixedLearner g_fixed;

}  // namespace

// Each measured call in a function of its own that the optimiser may not inline, clone or fold
// into its caller, so that callgrind's inclusive count per function is the call's cost.
extern "C" {
[[gnu::noipa]] void solar_fx_features_float(const solar::features::ImageView* v, int roi_top_row) {
    g_float_features.compute(*v, roi_top_row);
}
[[gnu::noipa]] void solar_fx_features_fixed(const solar::features::ImageView* v, int roi_top_row) {
    g_fixed_features.compute(*v, roi_top_row);
}
[[gnu::noipa]] void solar_fx_predict_float(fx::FloatLearner::Output* u) {
    g_float.predict(g_float_features.input, *u);
}
[[gnu::noipa]] void solar_fx_predict_fixed(fx::FixedLearner::Output* u) {
    g_fixed.predict(g_fixed_features.input, *u);
}
[[gnu::noipa]] void solar_fx_update_float(const fx::FloatCode* u) {
    g_float.update(g_float_features.input, *u);
}
[[gnu::noipa]] void solar_fx_update_fixed(const fx::FixedCode* u) {
    g_fixed.update(g_fixed_features.input, *u);
}
}

int main(int argc, char** argv) {
    if (argc != 2) {
        std::cerr << "usage: solar-fx-kernel FRAMES (frames.bin, written by solar fxcompare)\n";
        return 2;
    }
    const auto frames = fx::read_kernel_frames(argv[1]);
    if (!frames || frames->empty()) {
        std::cerr << "solar-fx-kernel: " << argv[1] << " holds no frames\n";
        return 2;
    }
    if (!fx::reset_learners(g_float, g_fixed)) return 2;
    for (const fx::KeptFrame& k : *frames) {
        const solar::features::ImageView v = k.view();
        fx::FloatLearner::Output pf;
        fx::FixedLearner::Output pq;
        solar_fx_features_float(&v, k.roi_top_row);
        solar_fx_features_fixed(&v, k.roi_top_row);
        solar_fx_predict_float(&pf);
        solar_fx_predict_fixed(&pq);
        const auto uf = solar::learn::output_from<float, fx::cfg::kSteerChannels>(
            fx::kFloatEnc.encode(k.target));
        const auto uq = solar::learn::output_from<fx::Fixed, fx::cfg::kSteerChannels>(
            fx::kFixedEnc.encode(fx::Fixed{k.target}));
        solar_fx_update_float(&uf);
        solar_fx_update_fixed(&uq);
    }
    return 0;
}
