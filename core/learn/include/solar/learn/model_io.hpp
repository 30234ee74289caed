// Model files: a QHebb learner to and from a byte buffer (little-endian, versioned, CRC-32).
// The I/O itself belongs to the HAL's Storage; this only fills and checks bytes.
#pragma once

#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <span>
#include <string_view>
#include <type_traits>

#include "solar/learn/crc32.hpp"
#include "solar/learn/qhebb.hpp"

namespace solar::learn {

// Layout (all little-endian):
//   0  char[4] "SQHB"      4 u16 version (4)      6 u8 element bytes (4, 8; 2)
//   7  u8 scalar format: 0 IEEE floating point (float32 or float64 by the element bytes),
//      1 fixed point (a q16_16 learner storing its roots in uq2_14, 2 bytes each)
//   8  u32 M               12 u32 K
//   16 f64 x 11: q, gamma, gamma_positive, gamma_negative, coherence_power, marginal_power,
//                renormalise_below, match_high, match_low, coherence_high, coherence_low
//   104 u8 weighting  105 u8 normalise_columns  106 u8 divergence_power  107 u8 0  108 u32 0
//   112 u64 samples   120 f64 scale
//   128 K*M elements, column by column (K per input channel): floating point D (finite and
//       >= 0); fixed point the root D^(1/q) as uq2_14 (raw u16, every value valid)
//   end u32 CRC-32 of every byte before it
// The scale lies in [renormalise_below, 1] (it is folded back into D before it falls below);
// a fixed-point scale is a q31_32 value. Versions 2 and 3 had 0 at 7 (floating point). Version
// 2 had 0 at 106 and is read with divergence_power 1 (what it meant). Version 1 also stored the
// input weights; they are derived from D now (version 1 is refused).
inline constexpr std::array<char, 4> kModelMagic{'S', 'Q', 'H', 'B'};
inline constexpr std::uint16_t kModelVersion = 4;
inline constexpr std::uint16_t kModelVersionOldest = 2;  // the oldest version still read
inline constexpr std::size_t kModelHeaderBytes = 128;

enum class LoadError : std::uint8_t {
    kOk = 0,
    kTruncated,       // shorter than its header says, or than a header
    kBadMagic,        // not a solar model
    kBadVersion,      // a format version this build does not read
    kSizeMismatch,    // M or K differ from the learner's
    kScalarMismatch,  // the file's scalar (float32, float64, fixed q16_16) is not the learner's
    kBadChecksum,     // CRC-32 does not match: corrupted
    kBadParams,       // parameters out of their valid ranges
    kBadValues,       // a scale or linkage value that no learner can hold (non-finite, < 0)
    kParamsDiffer,    // valid, but not the parameters the program was built with (app's check)
};

[[nodiscard]] constexpr std::string_view to_string(LoadError e) noexcept {
    switch (e) {
        case LoadError::kOk:
            return "ok";
        case LoadError::kTruncated:
            return "truncated";
        case LoadError::kBadMagic:
            return "bad_magic";
        case LoadError::kBadVersion:
            return "bad_version";
        case LoadError::kSizeMismatch:
            return "size_mismatch";
        case LoadError::kScalarMismatch:
            return "scalar_mismatch";
        case LoadError::kBadChecksum:
            return "bad_checksum";
        case LoadError::kBadParams:
            return "bad_params";
        case LoadError::kBadValues:
            return "bad_values";
        case LoadError::kParamsDiffer:
            return "params_differ";
    }
    return "unknown";
}

namespace detail {
template <class T>
void put(std::span<std::byte> out, std::size_t at, T v) noexcept {
    static_assert(std::endian::native == std::endian::little,
                  "model files assume a little-endian host");
    std::memcpy(out.data() + at, &v, sizeof(T));
}
template <class T>
T get(std::span<const std::byte> in, std::size_t at) noexcept {
    T v;
    std::memcpy(&v, in.data() + at, sizeof(T));
    return v;
}
}  // namespace detail

// The scalar a learner computes in, as a model file names it.
enum class ScalarFormat : std::uint8_t { kUnknown = 0, kFloat32, kFloat64, kFixedQ16_16 };

[[nodiscard]] constexpr std::string_view to_string(ScalarFormat f) noexcept {
    switch (f) {
        case ScalarFormat::kFloat32:
            return "float32";
        case ScalarFormat::kFloat64:
            return "float64";
        case ScalarFormat::kFixedQ16_16:
            return "fixed q16_16 (uq2_14 linkage)";
        case ScalarFormat::kUnknown:
            break;
    }
    return "unknown";
}
// From the header's element bytes and format byte.
[[nodiscard]] constexpr ScalarFormat scalar_format(std::uint8_t bytes, std::uint8_t code) noexcept {
    if (code == 0 && bytes == 4) return ScalarFormat::kFloat32;
    if (code == 0 && bytes == 8) return ScalarFormat::kFloat64;
    if (code == 1 && bytes == 2) return ScalarFormat::kFixedQ16_16;
    return ScalarFormat::kUnknown;
}
// The format of a learner over S.
template <num::Real S>
[[nodiscard]] constexpr ScalarFormat scalar_format_of() noexcept {
    if constexpr (std::is_same_v<S, float>)
        return ScalarFormat::kFloat32;
    else if constexpr (std::is_same_v<S, double>)
        return ScalarFormat::kFloat64;
    else if constexpr (std::is_same_v<S, num::q16_16>)
        return ScalarFormat::kFixedQ16_16;
    else
        return ScalarFormat::kUnknown;
}

// What a model file says about itself, readable without knowing M and K in advance.
struct ModelInfo {
    LoadError status = LoadError::kTruncated;
    std::uint16_t version = 0;
    std::uint32_t inputs = 0;
    std::uint32_t outputs = 0;
    std::uint8_t scalar_bytes = 0;  // bytes per stored element
    ScalarFormat scalar = ScalarFormat::kUnknown;
    Params params{};
    std::uint64_t samples = 0;
    double scale = 0;
    std::size_t bytes = 0;  // the size the header implies
};

[[nodiscard]] inline ModelInfo inspect_model(std::span<const std::byte> in) noexcept {
    using detail::get;
    ModelInfo info;
    if (in.size() < 4) return info;
    if (std::memcmp(in.data(), kModelMagic.data(), 4) != 0) {
        info.status = LoadError::kBadMagic;
        return info;
    }
    if (in.size() < kModelHeaderBytes + 4) return info;
    info.version = get<std::uint16_t>(in, 4);
    if (info.version < kModelVersionOldest || info.version > kModelVersion) {
        info.status = LoadError::kBadVersion;
        return info;
    }
    info.scalar_bytes = get<std::uint8_t>(in, 6);
    info.scalar = scalar_format(info.scalar_bytes,
                                info.version >= 4 ? get<std::uint8_t>(in, 7) : std::uint8_t{0});
    info.inputs = get<std::uint32_t>(in, 8);
    info.outputs = get<std::uint32_t>(in, 12);
    Params& p = info.params;
    double* fields[] = {&p.q,
                        &p.gamma,
                        &p.gamma_positive,
                        &p.gamma_negative,
                        &p.coherence_power,
                        &p.marginal_power,
                        &p.renormalise_below,
                        &p.match_high,
                        &p.match_low,
                        &p.coherence_high,
                        &p.coherence_low};
    for (std::size_t i = 0; i < 11; ++i) *fields[i] = get<double>(in, 16 + 8 * i);
    p.weighting = static_cast<Weighting>(get<std::uint8_t>(in, 104));
    p.normalise_columns = get<std::uint8_t>(in, 105) != 0;
    p.divergence_power = info.version >= 3 ? get<std::uint8_t>(in, 106) : 1;
    info.samples = get<std::uint64_t>(in, 112);
    info.scale = get<double>(in, 120);
    info.bytes = kModelHeaderBytes +
                 static_cast<std::size_t>(info.inputs) * info.outputs * info.scalar_bytes + 4;
    if (in.size() < info.bytes) return info;  // truncated
    if (in.size() > info.bytes) {
        info.status = LoadError::kTruncated;  // a length that disagrees with the header
        return info;
    }
    const auto crc = get<std::uint32_t>(in, info.bytes - 4);
    if (crc32(in.first(info.bytes - 4)) != crc) {
        info.status = LoadError::kBadChecksum;
        return info;
    }
    const bool fixed = info.scalar == ScalarFormat::kFixedQ16_16;
    const double scalar_max = info.scalar_bytes == 4
                                  ? static_cast<double>(std::numeric_limits<float>::max())
                                  : std::numeric_limits<double>::max();
    if (fixed ? !fits_fixed(p, info.inputs) : !fits_scalar(p, scalar_max, info.inputs)) {
        info.status = LoadError::kBadParams;
        return info;
    }
    // NaN fails every comparison, so these refuse it too.
    // The learner compares its scale with the threshold in its own scalar.
    const double floor = info.scalar_bytes == 4
                             ? static_cast<double>(static_cast<float>(p.renormalise_below))
                         : fixed ? static_cast<double>(num::q16_16{p.renormalise_below})
                                 : p.renormalise_below;
    const bool scale_ok = info.scale >= floor && info.scale <= 1.0 &&
                          (!fixed || static_cast<double>(num::q31_32{info.scale}) == info.scale);
    bool values_ok = scale_ok && info.scalar != ScalarFormat::kUnknown;
    const std::size_t n = static_cast<std::size_t>(info.inputs) * info.outputs;
    for (std::size_t i = 0; values_ok && !fixed && i < n; ++i) {
        const std::size_t at = kModelHeaderBytes + i * info.scalar_bytes;
        const double d =
            info.scalar_bytes == 4 ? static_cast<double>(get<float>(in, at)) : get<double>(in, at);
        values_ok = d >= 0 && d <= std::numeric_limits<double>::max();
    }
    info.status = values_ok ? LoadError::kOk : LoadError::kBadValues;
    return info;
}

// The linkage C(k, j) of a checked model (inspect_model said kOk), from its stored element.
[[nodiscard]] inline double model_linkage(const ModelInfo& info, std::span<const std::byte> in,
                                          int k, int j) noexcept {
    const std::size_t at = kModelHeaderBytes + (static_cast<std::size_t>(j) * info.outputs +
                                                static_cast<std::size_t>(k)) *
                                                   info.scalar_bytes;
    const double q = info.params.q;
    switch (info.scalar) {
        case ScalarFormat::kFloat32:
            return std::pow(static_cast<double>(detail::get<float>(in, at)) * info.scale, 1 / q);
        case ScalarFormat::kFloat64:
            return std::pow(detail::get<double>(in, at) * info.scale, 1 / q);
        case ScalarFormat::kFixedQ16_16:
            return std::pow(info.scale, 1 / q) *
                   static_cast<double>(num::uq2_14::from_raw(detail::get<std::uint16_t>(in, at)));
        case ScalarFormat::kUnknown:
            break;
    }
    return 0;
}

template <int M, int K, num::Real S>
[[nodiscard]] constexpr std::size_t model_bytes() noexcept {
    return kModelHeaderBytes +
           static_cast<std::size_t>(M) * K * sizeof(typename QHebb<M, K, S>::Stored) + 4;
}

// Writes the learner into out (which must hold model_bytes()); returns bytes written, 0 if small.
template <int M, int K, num::Real S>
std::size_t save_model(const QHebb<M, K, S>& learner, std::span<std::byte> out) noexcept {
    using detail::put;
    const std::size_t n = model_bytes<M, K, S>();
    if (out.size() < n) return 0;
    std::memset(out.data(), 0, kModelHeaderBytes);
    std::memcpy(out.data(), kModelMagic.data(), 4);
    put<std::uint16_t>(out, 4, kModelVersion);
    using Stored = typename QHebb<M, K, S>::Stored;
    put<std::uint8_t>(out, 6, static_cast<std::uint8_t>(sizeof(Stored)));
    put<std::uint8_t>(out, 7, num::is_fixed_v<S> ? 1 : 0);
    put<std::uint32_t>(out, 8, static_cast<std::uint32_t>(M));
    put<std::uint32_t>(out, 12, static_cast<std::uint32_t>(K));
    const Params& p = learner.params();
    const double fields[] = {p.q,
                             p.gamma,
                             p.gamma_positive,
                             p.gamma_negative,
                             p.coherence_power,
                             p.marginal_power,
                             p.renormalise_below,
                             p.match_high,
                             p.match_low,
                             p.coherence_high,
                             p.coherence_low};
    for (std::size_t i = 0; i < 11; ++i) put<double>(out, 16 + 8 * i, fields[i]);
    put<std::uint8_t>(out, 104, static_cast<std::uint8_t>(p.weighting));
    put<std::uint8_t>(out, 105, p.normalise_columns ? 1 : 0);
    put<std::uint8_t>(out, 106, static_cast<std::uint8_t>(p.divergence_power));
    put<std::uint64_t>(out, 112, learner.samples());
    put<double>(out, 120, static_cast<double>(learner.raw_scale()));
    const std::size_t d_bytes = learner.raw().size() * sizeof(Stored);
    std::memcpy(out.data() + kModelHeaderBytes, learner.raw().data(), d_bytes);
    put<std::uint32_t>(out, n - 4, crc32(std::span<const std::byte>(out.data(), n - 4)));
    return n;
}

// Loads a model; on any error the learner is left exactly as it was. `scratch` holds the
// stored elements while they are checked (static storage, like the learner).
template <int M, int K, num::Real S>
struct ModelScratch {
    std::array<typename QHebb<M, K, S>::Stored, static_cast<std::size_t>(K) * M> d{};
};

template <int M, int K, num::Real S>
LoadError load_model(QHebb<M, K, S>& learner, std::span<const std::byte> in,
                     ModelScratch<M, K, S>& scratch) noexcept {
    const ModelInfo info = inspect_model(in);
    const bool header = in.size() >= kModelHeaderBytes + 4 &&
                        (info.status == LoadError::kTruncated || info.status == LoadError::kOk);
    // A float model in a fixed build, or the reverse, says so before a size mismatch (once the
    // header is whole and its checksum good).
    if (header && info.scalar != scalar_format_of<S>()) return LoadError::kScalarMismatch;
    if (info.status == LoadError::kTruncated && header &&
        (info.inputs != static_cast<std::uint32_t>(M) ||
         info.outputs != static_cast<std::uint32_t>(K)))
        return LoadError::kSizeMismatch;
    if (info.status != LoadError::kOk) return info.status;
    if (info.inputs != static_cast<std::uint32_t>(M) ||
        info.outputs != static_cast<std::uint32_t>(K))
        return LoadError::kSizeMismatch;
    // Parameters this scalar cannot hold at this size (e.g. a threshold that overflows float).
    if (!QHebb<M, K, S>::fits(info.params)) return LoadError::kBadParams;
    const std::size_t d_bytes = scratch.d.size() * sizeof(scratch.d[0]);
    std::memcpy(scratch.d.data(), in.data() + kModelHeaderBytes, d_bytes);  // checked by inspect
    learner.restore(info.params, scratch.d, typename QHebb<M, K, S>::Scale(info.scale),
                    info.samples);
    return LoadError::kOk;
}

}  // namespace solar::learn
