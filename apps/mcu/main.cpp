// The bare-metal program: the golden vectors of this scalar, then a small learner taught a
// synthetic road, with instruction counts per update and per prediction (qemu -icount).
#include <cstdint>

#include "config.hpp"
#include "golden.hpp"
#include "golden_fixed_vectors.hpp"
#include "golden_vectors.hpp"
#include "solar/mps2/board.hpp"

namespace {

using namespace solar;
using mcu::Scalar;

// The learner and its codes live in static storage (never on the stack).
mcu::Learner g_learner;

const channels::Encoder<channels::Cos2Basis, mcu::CellLayout> kCell{
    mcu::CellLayout{Scalar{0}, Scalar{1}}};
const channels::Encoder<channels::Cos2Basis, mcu::SteerLayout> kSteer{
    mcu::SteerLayout{Scalar{-1}, Scalar{1}}};

// A road seen from above: a bright band whose centre is at `offset` (-1 left .. 1 right) of an
// 8 x 8 grid, darker with distance from it; the car steers back towards the middle.
void road(double offset, selftest::Lcg& noise, mcu::Input& in) {
    in.clear();
    for (int row = 0; row < 8; ++row)
        for (int col = 0; col < 8; ++col) {
            const double x = (col - 3.5) / 3.5 - offset * (0.4 + 0.1 * row);
            double luma = 0.9 - 0.6 * (x < 0 ? -x : x) + 0.05 * (noise.unit() - 0.5);
            luma = luma < 0 ? 0 : (luma > 1 ? 1 : luma);
            in.add(kCell.encode(static_cast<Scalar>(luma)), (row * 8 + col) * mcu::kCellChannels);
        }
}

void line(const char* a, std::uint64_t v, const char* b) {
    mps2::write(a);
    mps2::write_u64(v);
    mps2::write(b);
}

bool golden() {
#if defined(SOLAR_MCU_FIXED)
    const int n = selftest::golden_mismatches(selftest::golden_run<Scalar>(),
                                              selftest::kGoldenFixedReference);
    line(n == 0 ? "PASS golden_fixed: " : "FAIL golden_fixed: ", static_cast<std::uint64_t>(n),
         " numbers differ from the committed vectors (0 is bit-exact)\n");
    return n == 0;
#else
    const double d =
        selftest::golden_distance(selftest::golden_run<Scalar>(), selftest::kGoldenReference);
    line(d <= 1 ? "PASS golden_float: " : "FAIL golden_float: ",
         static_cast<std::uint64_t>(d * 1000), " thousandths of the tolerance at worst\n");
    return d <= 1;
#endif
}

bool learner() {
    mcu::Input in;
    selftest::Lcg g{20261217u};
    if (!g_learner.reset(mcu::params())) {
        mps2::write("FAIL learner: the parameters do not fit this scalar\n");
        return false;
    }
    constexpr int kLessons = 600, kProbes = 100;
    std::uint64_t update_ticks = 0, predict_ticks = 0;
    for (int n = 0; n < kLessons; ++n) {
        const double offset = 2 * g.unit() - 1;
        road(offset, g, in);
        const auto target = learn::output_from<Scalar, mcu::kSteerChannels>(
            kSteer.encode(static_cast<Scalar>(-0.8 * offset)));
        const std::uint32_t t0 = mps2::systick();
        g_learner.update(in, target);
        update_ticks += mps2::ticks_between(t0, mps2::systick());
    }
    double error_sum = 0;
    for (int n = 0; n < kProbes; ++n) {
        const double offset = 2 * g.unit() - 1;
        road(offset, g, in);
        mcu::Learner::Output u;
        const std::uint32_t t0 = mps2::systick();
        g_learner.predict(in, u);
        predict_ticks += mps2::ticks_between(t0, mps2::systick());
        const auto modes = channels::decode_local<1>(kSteer.layout(), u);
        const double steer = modes.empty() ? 9.0 : static_cast<double>(modes.strongest().value);
        const double e = steer + 0.8 * offset;
        error_sum += e < 0 ? -e : e;
    }
    const double spacing = 2.0 / (mcu::kSteerChannels - 2);
    const double mean_error_spacings = error_sum / kProbes / spacing;
    const bool ok = mean_error_spacings < 0.2;  // measured 0.113 (fixed and soft float alike)
    mps2::write(ok ? "PASS learner: " : "FAIL learner: ");
    mps2::write(mcu::kScalarName);
    line(", ", mcu::kInputs, " inputs");
    line(" x ", mcu::kSteerChannels, " outputs, ");
    line("", sizeof(mcu::Learner), " bytes (linkage ");
    line("", mcu::Learner::kLinkageBytes, "); ");
    line("", kLessons, " lessons: ");
    line("", update_ticks * mps2::kNsPerTick / kLessons, " instructions an update, ");
    line("", predict_ticks * mps2::kNsPerTick / kProbes, " a prediction; mean steering error ");
    line("", static_cast<std::uint64_t>(mean_error_spacings * 1000),
         " thousandths of a channel spacing\n");
    return ok;
}

// The counter itself: 100,000 trips of a 4-instruction loop read about 400,000.
bool calibrate() {
    const std::uint32_t t0 = mps2::systick();
    for (std::uint32_t i = 0; i < 100000; ++i) asm volatile("nop");
    const std::uint64_t n = mps2::ticks_between(t0, mps2::systick()) * mps2::kNsPerTick;
    line("INFO counter: 100000 trips of a nop loop read ", n, " instructions\n");
    return n > 200000 && n < 800000;
}

}  // namespace

extern "C" int solar_main() {
    const bool counter_ok = calibrate();
    const bool golden_ok = golden();
    const bool learner_ok = learner();
    return counter_ok && golden_ok && learner_ok ? 0 : 1;
}
