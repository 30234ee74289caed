// Golden vectors: the writer that made the committed headers (host only: it uses stdio).
#include <cstdio>

#include "golden.hpp"

namespace solar::selftest {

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
