// The floating-point helpers of math.hpp: log_series against the double logarithm.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <string>

#include "solar/numeric/math.hpp"

namespace {

using solar::num::log_series;

double error_of(float x) {
    return std::abs(static_cast<double>(log_series(x)) - std::log(static_cast<double>(x)));
}
double bound_of(float x) {
    return 2e-7 + std::ldexp(std::abs(std::log(static_cast<double>(x))), -22);
}

// Within 2e-7 + 2^-22 |log x| on every 97th float from the smallest normal to the largest, and
// on a million random normal floats.
TEST(LogSeries, MeetsItsBoundOverEveryBinadeOfNormalFloats) {
    double worst = 0;
    const auto first = std::bit_cast<std::uint32_t>(std::numeric_limits<float>::min());
    const auto last = std::bit_cast<std::uint32_t>(std::numeric_limits<float>::max());
    for (std::uint32_t b = first; b <= last - 97; b += 97) {
        const float x = std::bit_cast<float>(b);
        ASSERT_LE(error_of(x), bound_of(x)) << "x = " << x;
        worst = std::max(worst, error_of(x) / bound_of(x));
    }
    std::mt19937 rng(7);
    std::uniform_int_distribution<std::uint32_t> bits(first, last);
    for (int i = 0; i < 1'000'000; ++i) {
        const float x = std::bit_cast<float>(bits(rng));
        ASSERT_LE(error_of(x), bound_of(x)) << "x = " << x;
    }
    RecordProperty("worst_error_over_bound", std::to_string(worst));
    EXPECT_GT(worst, 0.05);  // the bound is not loose by orders of magnitude
}

TEST(LogSeries, IsExactWhereTheLogarithmIsAndFiniteAtZero) {
    EXPECT_EQ(log_series(1.f), 0.f);
    EXPECT_FLOAT_EQ(log_series(2.f), std::numbers::ln2_v<float>);
    EXPECT_FLOAT_EQ(log_series(0.5f), -std::numbers::ln2_v<float>);
    EXPECT_FLOAT_EQ(log_series(std::sqrt(2.f)), 0.5f * std::numbers::ln2_v<float>);
    // 0 and subnormals: finite, at or below log of the smallest normal float.
    const float at_min = std::log(std::numeric_limits<float>::min());
    for (const float x : {0.f, std::numeric_limits<float>::denorm_min(), 1e-40f}) {
        EXPECT_TRUE(std::isfinite(log_series(x))) << x;
        EXPECT_LE(log_series(x), at_min + 1e-3f) << x;
    }
    EXPECT_EQ(0.f * log_series(0.f), 0.f);
}

}  // namespace
