// solar-bench-core: encode and decode cost per value for N = 7, 15, 31 channels, float and double
// (the learner in bench_learn.cpp, the tracker in bench_track.cpp).
#include <benchmark/benchmark.h>

#include <solar/channels/channels.hpp>

namespace {

namespace ch = solar::channels;

template <class S, int N>
void BM_Encode(benchmark::State& state) {
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<S, N>> enc({S(-1), S(1)});
    S x = S(-1);
    const S step = S(2) / S(997);
    for (auto _ : state) {
        auto code = enc.encode(x);
        benchmark::DoNotOptimize(code);
        x = x + step > S(1) ? S(-1) : x + step;
    }
    state.SetItemsProcessed(state.iterations());
}

// 64 encoded values spread over the range, decoded in turn by `decode`.
template <class S, int N, class Decode>
void run_decode(benchmark::State& state, Decode&& decode) {
    const ch::Encoder<ch::Cos2Basis, ch::LinearLayout<S, N>> enc({S(-1), S(1)});
    std::array<ch::Dense<S, N>, 64> inputs;
    for (std::size_t i = 0; i < inputs.size(); ++i)
        inputs[i] = enc.encode_dense(S(-1) + S(2) * S(i) / S(63));
    std::size_t i = 0;
    for (auto _ : state) {
        auto modes = decode(enc, inputs[i]);
        benchmark::DoNotOptimize(modes);
        i = (i + 1) & 63u;
    }
    state.SetItemsProcessed(state.iterations());
}

template <class S, int N>
void BM_DecodeLocal(benchmark::State& state) {
    run_decode<S, N>(
        state, [](const auto& enc, const auto& c) { return ch::decode_local<3>(enc.layout(), c); });
}

template <class S, int N>
void BM_DecodeMl(benchmark::State& state) {
    run_decode<S, N>(state, [](const auto& enc, const auto& c) { return ch::decode_ml(enc, c); });
}

#define SOLAR_BENCH_N(F, N) \
    BENCHMARK(F<float, N>); \
    BENCHMARK(F<double, N>)

SOLAR_BENCH_N(BM_Encode, 7);
SOLAR_BENCH_N(BM_Encode, 15);
SOLAR_BENCH_N(BM_Encode, 31);
SOLAR_BENCH_N(BM_DecodeLocal, 7);
SOLAR_BENCH_N(BM_DecodeLocal, 15);
SOLAR_BENCH_N(BM_DecodeLocal, 31);
SOLAR_BENCH_N(BM_DecodeMl, 15);

}  // namespace

BENCHMARK_MAIN();
