// What a fuzz target asserts: a property every input must keep (not just "did not crash");
// a broken one prints why and aborts, which libFuzzer reports as a finding with its input.
#pragma once

#include <cstdio>
#include <cstdlib>

#define SOLAR_FUZZ_REQUIRE(cond, what)                                                            \
    do {                                                                                          \
        if (!(cond)) {                                                                            \
            std::fprintf(stderr, "fuzz property broken: %s (%s, %s:%d)\n", what, #cond, __FILE__, \
                         __LINE__);                                                               \
            std::abort();                                                                         \
        }                                                                                         \
    } while (0)
