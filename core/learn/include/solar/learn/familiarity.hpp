// Self-assessment relative to experience [ours]: how familiar the views looked while the
// person drove (decaying histograms of the mismatch 1 - match and of the coherence), so that
// "unsure" and "lost" are judged against this car's own taught views, not one fixed number
// for every road, camera and light. Fixed size, no heap.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "solar/numeric/math.hpp"

namespace solar::learn {

struct FamiliarityParams {
    // The reference: the mismatch exceeded, and the coherence undercut, by this share of the
    // taught frames (an upper and a lower quantile; 5 % is many frames, so a handful of odd
    // ones do not move it).
    double share = 0.05;
    // Unsure (the flag) beyond flag_factor x the reference (mismatch above it, coherence
    // below the reference / flag_factor, or / coherence_factor when that is set); lost beyond
    // lost_factor x its mismatch. Neither is ever stricter than the absolute match_low and
    // coherence_low: a road whose taught views match worse lowers the bars, none raises them.
    double flag_factor = 2.0;
    double lost_factor = 3.0;
    // The coherence is flagged below its reference / coherence_factor (0: / flag_factor). How
    // the histograms are read, not how they were made: familiarity files do not keep it, a
    // loaded one is read with the learner's. (operator== compares it like every field.)
    double coherence_factor = 0.0;
    // ... nor laxer than these floors, whatever was taught or loaded: a car taught on views it
    // never matched (or given such a file) still asks and still stops.
    double flag_floor = 0.7;        // of the match flag threshold
    double lost_floor = 0.6;        // of the match lost threshold
    double coherence_floor = 5e-4;  // of the coherence flag threshold
    // Each lesson multiplies the histograms by 1 - forget (the last ~1/forget lessons count).
    double forget = 1e-3;
    // Fewer lessons than this in the histograms: the absolute thresholds apply. (The drive
    // loop also waits for as many lessons of the learner before it adds any: the first views
    // of an empty model match poorly and say nothing of the road.)
    std::uint32_t min_lessons = 300;

    [[nodiscard]] constexpr bool valid() const noexcept {
        return share > 0 && share < 0.5 && flag_factor >= 1 && lost_factor >= flag_factor &&
               (coherence_factor == 0 || (coherence_factor >= 1 && coherence_factor <= 64)) &&
               lost_factor <= 64 && lost_floor >= 0 && flag_floor >= lost_floor && flag_floor < 1 &&
               coherence_floor >= 0 && coherence_floor < 1 && forget > 0 && forget < 0.5 &&
               min_lessons >= 1;
    }
    friend constexpr bool operator==(const FamiliarityParams&, const FamiliarityParams&) = default;
};

// A decaying histogram of a value in (0, 1] on a log2 scale: kBins quarter octaves from 2^-16
// (anything smaller falls in the first bin).
template <num::Real S = float>
class LogHistogram {
public:
    static constexpr int kBins = 64;
    static constexpr S kLog2Lo{-16}, kBinWidth{0.25};

    void clear() noexcept { bins_.fill(S{0}); }
    void add(S x, S keep) noexcept {
        for (S& b : bins_) b *= keep;
        bins_[static_cast<std::size_t>(bin_of(x))] += S{1};
    }
    // The smallest bin edge with at most `share` of the mass above it (an upper quantile).
    [[nodiscard]] S upper(S share) const noexcept {
        const S limit = share * total();
        S above{0};
        int b = kBins - 1;
        for (; b > 0; --b) {
            above += bins_[static_cast<std::size_t>(b)];
            if (above > limit) break;
        }
        return edge(b + 1);
    }
    // The largest bin edge with at most `share` of the mass below it (a lower quantile).
    [[nodiscard]] S lower(S share) const noexcept {
        const S limit = share * total();
        S below{0};
        int b = 0;
        for (; b < kBins - 1; ++b) {
            below += bins_[static_cast<std::size_t>(b)];
            if (below > limit) break;
        }
        return edge(b);
    }
    [[nodiscard]] S total() const noexcept {
        S t{0};
        for (const S b : bins_) t += b;
        return t;
    }
    [[nodiscard]] const std::array<S, kBins>& bins() const noexcept { return bins_; }
    void restore(int b, S mass) noexcept { bins_[static_cast<std::size_t>(b)] = mass; }

private:
    [[nodiscard]] static int bin_of(S x) noexcept {
        if (!(x > S{0})) return 0;
        const S b = std::floor((std::log2(x) - kLog2Lo) / kBinWidth);
        return b < S{0} ? 0 : (b >= S(kBins) ? kBins - 1 : static_cast<int>(b));
    }
    [[nodiscard]] static S edge(int b) noexcept {
        return std::exp2(kLog2Lo + static_cast<S>(b) * kBinWidth);
    }
    std::array<S, kBins> bins_{};
};

template <num::Real S = float>
class Familiarity {
public:
    struct Thresholds {
        S match_flag{0};      // match below this: unsure (the flag)
        S match_lost{0};      // match below this: lost (the failsafe after its timeout)
        S coherence_flag{0};  // coherence below this: unsure
        bool relative = false;
    };

    explicit Familiarity(const FamiliarityParams& p = {}) noexcept : params_(p) {}

    void reset() noexcept {
        mismatch_.clear();
        coherence_.clear();
        lessons_ = 0;
    }
    [[nodiscard]] const FamiliarityParams& params() const noexcept { return params_; }
    [[nodiscard]] std::uint64_t lessons() const noexcept { return lessons_; }

    // A frame the person drove: the learner's match and coherence on it (before the lesson).
    void add(S match, S coherence) noexcept {
        if (!num::is_finite(match) || !num::is_finite(coherence)) return;
        const auto keep = static_cast<S>(1.0 - params_.forget);
        mismatch_.add(S{1} - std::clamp(match, S{0}, S{1}), keep);
        coherence_.add(std::clamp(coherence, S{0}, S{1}), keep);
        ++lessons_;
    }

    // The thresholds: relative ones once enough lessons were seen, otherwise the absolute
    // `match_low` and `coherence_low` (a car that was never taught). The relative ones are
    // never above the absolute ones nor below the floors (FamiliarityParams).
    [[nodiscard]] Thresholds thresholds(S match_low, S coherence_low) const noexcept {
        Thresholds t{match_low, match_low, coherence_low, false};
        if (lessons_ < params_.min_lessons) return t;
        const auto share = static_cast<S>(params_.share);
        const auto flag = static_cast<S>(params_.flag_factor);
        const S mis = mismatch_.upper(share);
        // At most hi (the absolute threshold), at least lo unless that is above hi.
        const auto between = [](S x, S lo, S hi) { return std::min(hi, std::max(x, lo)); };
        t.match_flag = between(S{1} - flag * mis, static_cast<S>(params_.flag_floor), match_low);
        t.match_lost = between(S{1} - static_cast<S>(params_.lost_factor) * mis,
                               static_cast<S>(params_.lost_floor), match_low);
        const auto coherence_factor =
            params_.coherence_factor > 0 ? static_cast<S>(params_.coherence_factor) : flag;
        t.coherence_flag = between(coherence_.lower(share) / coherence_factor,
                                   static_cast<S>(params_.coherence_floor), coherence_low);
        t.relative = true;
        return t;
    }

    [[nodiscard]] const LogHistogram<S>& mismatch() const noexcept { return mismatch_; }
    [[nodiscard]] const LogHistogram<S>& coherence() const noexcept { return coherence_; }
    // Model loading: the histograms' masses and the lesson count (values checked by the caller).
    void restore(const std::array<S, LogHistogram<S>::kBins>& mismatch,
                 const std::array<S, LogHistogram<S>::kBins>& coherence,
                 std::uint64_t lessons) noexcept {
        for (int b = 0; b < LogHistogram<S>::kBins; ++b) {
            mismatch_.restore(b, mismatch[static_cast<std::size_t>(b)]);
            coherence_.restore(b, coherence[static_cast<std::size_t>(b)]);
        }
        lessons_ = lessons;
    }

private:
    FamiliarityParams params_;
    LogHistogram<S> mismatch_, coherence_;
    std::uint64_t lessons_ = 0;
};

}  // namespace solar::learn
