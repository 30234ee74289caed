// Golden vectors: the distance to the committed reference (no I/O: the microcontroller runs it).
#include "golden.hpp"

#include <cmath>

namespace solar::selftest {

double golden_distance(const GoldenResult& got, const GoldenResult& ref) noexcept {
    if (got.encode_first != ref.encode_first || got.samples != ref.samples) return 1e9;
    double worst = 0;
    const auto cmp = [&](double a, double b) {
        const double d = std::abs(a - b) / (kGoldenTolerance * (1 + std::abs(b)));
        worst = std::isfinite(d) ? std::max(worst, d) : 1e9;
    };
    for (std::size_t i = 0; i < got.encode_weight.size(); ++i)
        cmp(got.encode_weight[i], ref.encode_weight[i]);
    for (std::size_t i = 0; i < got.decode_value.size(); ++i)
        cmp(got.decode_value[i], ref.decode_value[i]);
    for (std::size_t i = 0; i < got.decode_two.size(); ++i)
        cmp(got.decode_two[i], ref.decode_two[i]);
    for (std::size_t i = 0; i < got.predict.size(); ++i) cmp(got.predict[i], ref.predict[i]);
    cmp(got.linkage_sum, ref.linkage_sum);
    return worst;
}

int golden_mismatches(const GoldenResult& got, const GoldenResult& ref) noexcept {
    int n = 0;
    const auto count = [&](const auto& a, const auto& b) {
        for (std::size_t i = 0; i < a.size(); ++i) n += a[i] == b[i] ? 0 : 1;
    };
    count(got.encode_first, ref.encode_first);
    count(got.encode_weight, ref.encode_weight);
    count(got.decode_value, ref.decode_value);
    count(got.decode_two, ref.decode_two);
    count(got.predict, ref.predict);
    n += got.linkage_sum == ref.linkage_sum ? 0 : 1;
    n += got.samples == ref.samples ? 0 : 1;
    return n;
}

}  // namespace solar::selftest
