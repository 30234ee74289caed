// The learner's golden vectors: encode, decode, update and predict on a small fixed problem,
// computed for any scalar. The committed values (golden_vectors.hpp) come from the double
// reference on the host; the car's float build must agree within kGoldenTolerance. The fixed
// learner (q16_16) has its own (golden_fixed_vectors.hpp), met bit for bit on every CPU: its
// results are integers (q16_16 and uq2_14 values are exact doubles, and so is their sum).
#pragma once

#include <array>
#include <cstdint>

#include "solar/channels/channels.hpp"
#include "solar/learn/learn.hpp"

namespace solar::selftest {

inline constexpr int kGoldenValues = 17;   // encoded and decoded scalars
inline constexpr int kGoldenInputs = 64;   // 8 scalars x 8 channels
inline constexpr int kGoldenOutputs = 15;  // the steering layout
inline constexpr int kGoldenLessons = 300;
inline constexpr int kGoldenProbes = 4;
// |float - double| <= kGoldenTolerance x (1 + |double|): float's 24-bit mantissa after 300
// lessons (the power q = 4 and the renormalisation) stays near 1e-6; 1e-4 leaves room for
// another CPU's fused multiply-add and libm, and is far below a channel spacing (1/7).
inline constexpr double kGoldenTolerance = 1e-4;

struct GoldenResult {
    std::array<int, kGoldenValues> encode_first{};
    std::array<double, kGoldenValues * 3> encode_weight{};
    std::array<double, kGoldenValues> decode_value{};    // the value back from its own code
    std::array<double, kGoldenProbes * 2> decode_two{};  // two values mixed: both modes, ascending
    std::array<double, kGoldenProbes * kGoldenOutputs> predict{};  // after the lessons
    double linkage_sum = 0;  // of the stored elements (D; fixed: its roots) times the scale
    std::uint64_t samples = 0;
};

// A reproducible integer sequence (no library distribution: the same on every CPU).
struct Lcg {
    std::uint32_t s;
    std::uint32_t next() noexcept { return s = s * 1664525u + 1013904223u; }
    double unit() noexcept { return (next() >> 8) * (1.0 / 16777216.0); }  // [0, 1)
};

template <num::Real S>
GoldenResult golden_run() noexcept {
    using Out = channels::LinearLayout<S, kGoldenOutputs>;
    using In = channels::LinearLayout<S, 8>;
    const channels::Encoder<channels::Cos2Basis, Out> out_enc(Out(S(-1), S(1)));
    const channels::Encoder<channels::Cos2Basis, In> in_enc(In(S(0), S(1)));
    GoldenResult r;
    for (int i = 0; i < kGoldenValues; ++i) {
        const S v = S(-1) + S(2) * static_cast<S>(i) / S(kGoldenValues - 1);
        const auto code = out_enc.encode(v);
        r.encode_first[static_cast<std::size_t>(i)] = code.first;
        for (std::size_t k = 0; k < 3; ++k)
            r.encode_weight[static_cast<std::size_t>(i) * 3 + k] =
                static_cast<double>(code.weight[k]);
        channels::Dense<S, kGoldenOutputs> u = channels::Dense<S, kGoldenOutputs>::Zero();
        for (int k = 0; k < 3; ++k) u(code.index(k)) += code.weight[static_cast<std::size_t>(k)];
        const auto modes = channels::decode_local<1>(out_enc.layout(), u);
        r.decode_value[static_cast<std::size_t>(i)] =
            modes.empty() ? 99.0 : static_cast<double>(modes.strongest().value);
    }
    for (int p = 0; p < kGoldenProbes; ++p) {
        const S a = S(-0.8) + S(0.1) * static_cast<S>(p), b = S(0.5) + S(0.1) * static_cast<S>(p);
        channels::Dense<S, kGoldenOutputs> u = channels::Dense<S, kGoldenOutputs>::Zero();
        for (const S v : {a, b}) {
            const auto code = out_enc.encode(v);
            for (int k = 0; k < 3; ++k)
                u(code.index(k)) += code.weight[static_cast<std::size_t>(k)];
        }
        // Both values come back as modes of equal evidence: recorded in ascending order (the
        // order of a tie is rounding's).
        const auto modes = channels::decode_local<2>(out_enc.layout(), u);
        const double m0 = modes.count > 0 ? static_cast<double>(modes[0].value) : 99.0;
        const double m1 = modes.count > 1 ? static_cast<double>(modes[1].value) : 99.0;
        r.decode_two[static_cast<std::size_t>(p * 2)] = m0 < m1 ? m0 : m1;
        r.decode_two[static_cast<std::size_t>(p * 2 + 1)] = m0 < m1 ? m1 : m0;
    }
    static learn::QHebb<kGoldenInputs, kGoldenOutputs, S> learner;
    learn::Params params;
    params.q = 4;
    params.gamma = 0.01;
    params.weighting = learn::Weighting::kDivergence;
    // Fixed point folds the lazy scale back sooner (fits_fixed).
    if constexpr (num::is_fixed_v<S>) params.renormalise_below = 1.0 / 128;
    learner.reset(params);
    const auto input = [&](Lcg& g, double& target) {
        learn::SparseInput<S, kGoldenInputs, 24> v;
        double sum = 0;
        for (int j = 0; j < 8; ++j) {
            const double x = g.unit();
            sum += j < 4 ? x : -x;
            v.add(in_enc.encode(static_cast<S>(x)), j * 8);
        }
        target = sum / 2 < -1 ? -1 : (sum / 2 > 1 ? 1 : sum / 2);  // steer from what it sees
        return v;
    };
    Lcg g{20261216u};
    for (int n = 0; n < kGoldenLessons; ++n) {
        double target = 0;
        const auto v = input(g, target);
        const auto u =
            learn::output_from<S, kGoldenOutputs>(out_enc.encode(static_cast<S>(target)));
        (void)learner.update(v, u);
    }
    for (int p = 0; p < kGoldenProbes; ++p) {
        double target = 0;
        const auto v = input(g, target);
        channels::Dense<S, kGoldenOutputs> u;
        if (!learner.predict(v, u)) u.setConstant(S(-1));
        for (int k = 0; k < kGoldenOutputs; ++k)
            r.predict[static_cast<std::size_t>(p * kGoldenOutputs + k)] = static_cast<double>(u(k));
    }
    double sum = 0;
    for (const auto d : learner.raw()) sum += static_cast<double>(d);
    r.linkage_sum = sum * static_cast<double>(learner.scale());
    r.samples = learner.samples();
    return r;
}

// How far `got` is from the committed reference, in units of the tolerance (<= 1 passes);
// integers (first channels, samples) must match exactly (else a large number).
double golden_distance(const GoldenResult& got, const GoldenResult& ref) noexcept;
// How many of the numbers differ from the reference at all (0: bit-exact; the fixed learner).
int golden_mismatches(const GoldenResult& got, const GoldenResult& ref) noexcept;

}  // namespace solar::selftest

namespace solar::selftest {
// Writes the header that holds `r` as `name` (kGoldenReference: golden_vectors.hpp, from the
// double learner; kGoldenFixedReference: golden_fixed_vectors.hpp, from the fixed one).
bool write_golden_header(const GoldenResult& r, const char* path,
                         const char* name = "kGoldenReference",
                         const char* made_by = "the double reference (golden_run<double>)",
                         const char* env = "SOLAR_WRITE_GOLDEN") noexcept;
}  // namespace solar::selftest
