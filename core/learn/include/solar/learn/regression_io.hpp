// Regression files: a LocalRegression to and from a byte buffer (little-endian, versioned,
// CRC-32), so a reboot keeps what the local regressions learnt. Fills and checks bytes only.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>

#include "solar/learn/model_io.hpp"
#include "solar/learn/regression.hpp"

namespace solar::learn {

// Layout (all little-endian):
//   0  char[4] "SRLS"   4 u16 version (1)   6 u8 scalar bytes (4, 8)   7 u8 0
//   8  u32 K            12 u32 P
//   16 f64 drift        24 f64 prior_variance      32 f64 shrink_weight
//   40 K scalars: training weights (finite, >= 0)
//   then per channel: P coefficients, then the covariance's upper triangle row by row
//   (P (P + 1) / 2 scalars; it is symmetric), all finite
//   end u32 CRC-32 of every byte before it
inline constexpr std::array<char, 4> kRegressionMagic{'S', 'R', 'L', 'S'};
inline constexpr std::uint16_t kRegressionVersion = 1;
inline constexpr std::size_t kRegressionHeaderBytes = 40;

template <int K, int P, num::Real S>
[[nodiscard]] constexpr std::size_t regression_bytes() noexcept {
    constexpr std::size_t per_channel = P + static_cast<std::size_t>(P) * (P + 1) / 2;
    return kRegressionHeaderBytes + (K + K * per_channel) * sizeof(S) + 4;
}

// Writes `r` into `out` (which must hold regression_bytes()); bytes written, 0 if too small.
template <int K, int P, num::Real S>
std::size_t save_regression(const LocalRegression<K, P, S>& r, std::span<std::byte> out) noexcept {
    using detail::put;
    const std::size_t n = regression_bytes<K, P, S>();
    if (out.size() < n) return 0;
    std::memset(out.data(), 0, kRegressionHeaderBytes);
    std::memcpy(out.data(), kRegressionMagic.data(), 4);
    put<std::uint16_t>(out, 4, kRegressionVersion);
    put<std::uint8_t>(out, 6, static_cast<std::uint8_t>(sizeof(S)));
    put<std::uint32_t>(out, 8, static_cast<std::uint32_t>(K));
    put<std::uint32_t>(out, 12, static_cast<std::uint32_t>(P));
    put<double>(out, 16, static_cast<double>(r.params().drift));
    put<double>(out, 24, static_cast<double>(r.params().prior_variance));
    put<double>(out, 32, static_cast<double>(r.params().shrink_weight));
    std::size_t at = kRegressionHeaderBytes;
    for (int k = 0; k < K; ++k, at += sizeof(S)) put<S>(out, at, r.channel_weight(k));
    for (int k = 0; k < K; ++k) {
        for (int i = 0; i < P; ++i, at += sizeof(S)) put<S>(out, at, r.coefficients(k)(i));
        const auto& c = r.covariance(k);
        for (int i = 0; i < P; ++i)
            for (int j = i; j < P; ++j, at += sizeof(S)) put<S>(out, at, c(i, j));
    }
    put<std::uint32_t>(out, n - 4, crc32(std::span<const std::byte>(out.data(), n - 4)));
    return n;
}

// Loads `in` into `r`; on any error `r` is left exactly as it was. kParamsDiffer when the file
// is sound but was made with other regression parameters than `r` has (the program's).
template <int K, int P, num::Real S>
LoadError load_regression(LocalRegression<K, P, S>& r, std::span<const std::byte> in) noexcept {
    using detail::get;
    constexpr std::size_t n = regression_bytes<K, P, S>();
    if (in.size() < kRegressionHeaderBytes + 4) return LoadError::kTruncated;
    if (std::memcmp(in.data(), kRegressionMagic.data(), 4) != 0) return LoadError::kBadMagic;
    if (get<std::uint16_t>(in, 4) != kRegressionVersion) return LoadError::kBadVersion;
    if (get<std::uint8_t>(in, 6) != sizeof(S) ||
        get<std::uint32_t>(in, 8) != static_cast<std::uint32_t>(K) ||
        get<std::uint32_t>(in, 12) != static_cast<std::uint32_t>(P))
        return LoadError::kSizeMismatch;
    if (in.size() != n) return LoadError::kTruncated;
    if (crc32(in.first(n - 4)) != get<std::uint32_t>(in, n - 4)) return LoadError::kBadChecksum;
    const auto& p = r.params();
    if (get<double>(in, 16) != static_cast<double>(p.drift) ||
        get<double>(in, 24) != static_cast<double>(p.prior_variance) ||
        get<double>(in, 32) != static_cast<double>(p.shrink_weight))
        return LoadError::kParamsDiffer;
    // Every value checked before anything changes.
    std::size_t at = kRegressionHeaderBytes;
    for (int k = 0; k < K; ++k, at += sizeof(S)) {
        const S w = get<S>(in, at);
        if (!num::is_finite(w) || w < S{0}) return LoadError::kBadValues;
    }
    for (; at < n - 4; at += sizeof(S))
        if (!num::is_finite(get<S>(in, at))) return LoadError::kBadValues;
    at = kRegressionHeaderBytes;
    for (int k = 0; k < K; ++k, at += sizeof(S)) r.restore_weight(k, get<S>(in, at));
    for (int k = 0; k < K; ++k) {
        for (int i = 0; i < P; ++i, at += sizeof(S)) r.restore_coefficient(k, i, get<S>(in, at));
        for (int i = 0; i < P; ++i)
            for (int j = i; j < P; ++j, at += sizeof(S))
                r.restore_covariance(k, i, j, get<S>(in, at));
    }
    return LoadError::kOk;
}

}  // namespace solar::learn
