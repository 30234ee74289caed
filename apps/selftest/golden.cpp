// Golden vectors: the distance to the committed reference, and the writer that made it.
#include "golden.hpp"

#include <cmath>
#include <cstdio>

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

bool write_golden_header(const GoldenResult& r, const char* path, const char* name,
                         const char* made_by, const char* env) noexcept {
    std::FILE* f = std::fopen(path, "w");
    if (!f) return false;
    std::fprintf(f,
                 "// The learner's golden vectors, made by %s.\n// Regenerate: %s=<this file> "
                 "test_selftest --gtest_filter='Golden.*'\n#pragma once\n\n#include "
                 "\"golden.hpp\"\n\nnamespace solar::selftest {\n\n// clang-format off\n"
                 "inline constexpr GoldenResult %s{\n",
                 made_by, env, name);
    const auto ints = [&](const auto& a) {
        std::fprintf(f, "    {{");
        for (std::size_t i = 0; i < a.size(); ++i) std::fprintf(f, "%s%d", i ? ", " : "", a[i]);
        std::fprintf(f, "}},\n");
    };
    const auto reals = [&](const auto& a) {
        std::fprintf(f, "    {{");
        for (std::size_t i = 0; i < a.size(); ++i)
            std::fprintf(f, "%s%s%.17g", i ? "," : "", i % 4 ? " " : "\n     ", a[i]);
        std::fprintf(f, "}},\n");
    };
    ints(r.encode_first);
    reals(r.encode_weight);
    reals(r.decode_value);
    reals(r.decode_two);
    reals(r.predict);
    std::fprintf(f,
                 "    %.17g,\n    %lluu};\n// clang-format on\n\n}  // namespace solar::selftest\n",
                 r.linkage_sum, static_cast<unsigned long long>(r.samples));
    return std::fclose(f) == 0;
}

}  // namespace solar::selftest
