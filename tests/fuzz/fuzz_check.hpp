// What a fuzz target asserts: a property every input must keep (not just "did not crash");
// a broken one prints why and aborts, which libFuzzer reports as a finding with its input.
// Also a hash of a whole input, to send a share of the inputs down a costly path.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

namespace solar::fuzz {
// FNV-1a over every byte: an input's mutants land anywhere, so a path taken on some of its
// values keeps its share of the executions. Chosen by a byte of the input, the path's inputs
// filled the corpus (their coverage keeps them there, their mutants keep the byte) and took 90 %
// of fuzz_can's and fuzz_v4l2_frame's time.
[[nodiscard]] inline std::uint32_t input_hash(const std::uint8_t* data, std::size_t size) {
    std::uint32_t hash = 2166136261u;
    for (std::size_t i = 0; i < size; ++i) hash = (hash ^ data[i]) * 16777619u;
    return hash;
}
}  // namespace solar::fuzz

#define SOLAR_FUZZ_REQUIRE(cond, what)                                                            \
    do {                                                                                          \
        if (!(cond)) {                                                                            \
            std::fprintf(stderr, "fuzz property broken: %s (%s, %s:%d)\n", what, #cond, __FILE__, \
                         __LINE__);                                                               \
            std::abort();                                                                         \
        }                                                                                         \
    } while (0)
