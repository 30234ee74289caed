// Familiarity files: the self-assessment's histograms to and from a byte buffer
// (little-endian, versioned, CRC-32), so a rebooted car judges its views as before.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>

#include "solar/learn/familiarity.hpp"
#include "solar/learn/model_io.hpp"

namespace solar::learn {

// Layout (all little-endian):
//   0  char[4] "SFAM"   4 u16 version (1)   6 u8 scalar bytes (4, 8)   7 u8 0
//   8  u32 bins         12 u32 min_lessons
//   16 f64 share        24 f64 flag_factor   32 f64 lost_factor   40 f64 flag_floor
//   48 f64 lost_floor   56 f64 coherence_floor   64 f64 forget   72 u64 lessons
//   80 bins scalars: the mismatch histogram, then bins scalars: the coherence histogram
//      (finite, >= 0)
//   end u32 CRC-32 of every byte before it
// A file whose parameters differ from the learner's is refused, except coherence_factor,
// which is not kept: it only says how the histograms are read, and a loaded file is read with
// the learner's.
inline constexpr std::array<char, 4> kFamiliarityMagic{'S', 'F', 'A', 'M'};
inline constexpr std::uint16_t kFamiliarityVersion = 1;
inline constexpr std::size_t kFamiliarityHeaderBytes = 80;

template <num::Real S>
[[nodiscard]] constexpr std::size_t familiarity_bytes() noexcept {
    return kFamiliarityHeaderBytes + 2 * LogHistogram<S>::kBins * sizeof(S) + 4;
}

// Writes `f` into `out` (which must hold familiarity_bytes()); bytes written, 0 if too small.
template <num::Real S>
std::size_t save_familiarity(const Familiarity<S>& f, std::span<std::byte> out) noexcept {
    using detail::put;
    constexpr std::size_t n = familiarity_bytes<S>();
    if (out.size() < n) return 0;
    std::memset(out.data(), 0, kFamiliarityHeaderBytes);
    std::memcpy(out.data(), kFamiliarityMagic.data(), 4);
    put<std::uint16_t>(out, 4, kFamiliarityVersion);
    put<std::uint8_t>(out, 6, static_cast<std::uint8_t>(sizeof(S)));
    put<std::uint32_t>(out, 8, static_cast<std::uint32_t>(LogHistogram<S>::kBins));
    put<std::uint32_t>(out, 12, f.params().min_lessons);
    const FamiliarityParams& p = f.params();
    std::size_t at = 16;
    for (const double v : {p.share, p.flag_factor, p.lost_factor, p.flag_floor, p.lost_floor,
                           p.coherence_floor, p.forget})
        put<double>(out, at, v), at += 8;
    put<std::uint64_t>(out, 72, f.lessons());
    at = kFamiliarityHeaderBytes;
    for (const LogHistogram<S>* h : {&f.mismatch(), &f.coherence()})
        for (const S b : h->bins()) put<S>(out, at, b), at += sizeof(S);
    put<std::uint32_t>(out, n - 4, crc32(std::span<const std::byte>(out.data(), n - 4)));
    return n;
}

// Loads `in` into `f`; on any error `f` is left exactly as it was. kParamsDiffer when the file
// is sound but was made with other parameters than `f` has (the program's).
template <num::Real S>
LoadError load_familiarity(Familiarity<S>& f, std::span<const std::byte> in) noexcept {
    using detail::get;
    constexpr auto kBins = static_cast<std::size_t>(LogHistogram<S>::kBins);
    constexpr std::size_t n = familiarity_bytes<S>();
    if (in.size() < kFamiliarityHeaderBytes + 4) return LoadError::kTruncated;
    if (std::memcmp(in.data(), kFamiliarityMagic.data(), 4) != 0) return LoadError::kBadMagic;
    if (get<std::uint16_t>(in, 4) != kFamiliarityVersion) return LoadError::kBadVersion;
    if (get<std::uint8_t>(in, 6) != sizeof(S) ||
        get<std::uint32_t>(in, 8) != static_cast<std::uint32_t>(kBins))
        return LoadError::kSizeMismatch;
    if (in.size() != n) return LoadError::kTruncated;
    if (crc32(in.first(n - 4)) != get<std::uint32_t>(in, n - 4)) return LoadError::kBadChecksum;
    const FamiliarityParams& p = f.params();
    if (get<std::uint32_t>(in, 12) != p.min_lessons) return LoadError::kParamsDiffer;
    std::size_t at = 16;
    for (const double v : {p.share, p.flag_factor, p.lost_factor, p.flag_floor, p.lost_floor,
                           p.coherence_floor, p.forget}) {
        if (get<double>(in, at) != v) return LoadError::kParamsDiffer;
        at += 8;
    }
    std::array<S, kBins> mismatch{}, coherence{};
    at = kFamiliarityHeaderBytes;
    for (std::array<S, kBins>* h : {&mismatch, &coherence})
        for (S& b : *h) {
            b = get<S>(in, at);
            at += sizeof(S);
            if (!num::is_finite(b) || b < S{0}) return LoadError::kBadValues;
        }
    f.restore(mismatch, coherence, get<std::uint64_t>(in, 72));
    return LoadError::kOk;
}

}  // namespace solar::learn
