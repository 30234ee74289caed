// The drive app's learning state in one fixed-size object (statically allocated by the
// program), and its persistence through the board's Storage: both models in one file (a pair
// is loaded whole or not at all), saved atomically, and a file that cannot be used is kept
// aside under another name or, if it cannot be, never overwritten.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <span>
#include <string_view>

#include "drive/config.hpp"
#include "solar/hal/interfaces.hpp"

namespace solar::drive {

// The model file: a 24-byte header ("SDRV", u16 version 3, u16 0, u32 steering model bytes,
// u32 throttle model bytes, u32 regression bytes, u32 familiarity bytes), then the steering and
// the throttle model (core/learn model format), the local regressions (regression_io.hpp) and
// the self-assessment's familiarity (familiarity_io.hpp), each with its own CRC-32. Older
// versions are still read: version 2 (the last u32 0, no familiarity: it starts empty) and
// version 1 (a 16-byte header, no regressions either).
inline constexpr std::string_view kModelName = "drive.model";
inline constexpr std::array<char, 4> kPairMagic{'S', 'D', 'R', 'V'};
inline constexpr std::uint16_t kPairVersion = 3;
inline constexpr std::size_t kPairHeaderBytes = 24;
inline constexpr std::size_t kPairHeaderBytesV1 = 16;

struct Brain {
    static constexpr std::size_t kSteerBytes =
        learn::model_bytes<config::kInputs, config::kSteerChannels, config::LearnerScalar>();
    static constexpr std::size_t kThrottleBytes =
        learn::model_bytes<config::kInputs, config::kThrottleChannels, config::LearnerScalar>();
    static constexpr std::size_t kRegressionBytes =
        learn::regression_bytes<config::kSteerChannels, config::Features::kRegressors,
                                config::Scalar>();
    static constexpr std::size_t kFamiliarityBytes = learn::familiarity_bytes<config::Scalar>();
    static constexpr std::size_t kBufferBytes =
        kPairHeaderBytes + kSteerBytes + kThrottleBytes + kRegressionBytes + kFamiliarityBytes;

    config::Features features;
    config::SteerLearner steer;
    config::ThrottleLearner throttle;
    config::SteerRegression regression{config::regression_params()};
    learn::Familiarity<config::Scalar> familiarity{config::familiarity_params()};
    learn::ModelScratch<config::kInputs, config::kSteerChannels, config::LearnerScalar>
        steer_scratch;
    learn::ModelScratch<config::kInputs, config::kThrottleChannels, config::LearnerScalar>
        throttle_scratch;
    config::Thumb float_thumb = config::Thumb::Zero();  // the thumbnail in float: thumb()
    std::array<std::byte, kBufferBytes> buffer{};       // the model file, loaded or being saved

    Brain() noexcept { reset(); }

    // The features' thumbnail as the (float) regressions read it: the copy thumb_to_float()
    // made after the last features.compute (a copy for a float learner too: 129 floats).
    [[nodiscard]] const config::Thumb& thumb() const noexcept { return float_thumb; }
    void thumb_to_float() noexcept { float_thumb = features.thumb.template cast<float>(); }
    // An empty model: what a car without a (usable) model file starts with.
    void reset() noexcept {
        steer.reset(config::learner_params());
        throttle.reset(config::throttle_params());
        regression.reset();
        familiarity.reset();
    }
};

enum class ModelState : std::uint8_t { kLoaded, kAbsent, kRefused, kUnreadable };

struct ModelReport {
    ModelState state = ModelState::kAbsent;
    // Why it was refused (the file's fault, for both, if it is no pair at all); kOk in a
    // refused file means this model was sound but its partner was not (a pair or nothing).
    learn::LoadError error = learn::LoadError::kOk;
    std::array<char, 64> kept_as{};  // where a refused file was put aside (empty: it could not be)
    [[nodiscard]] std::string_view kept_name() const noexcept { return kept_as.data(); }
};

struct PairReport {
    ModelReport steer, throttle;
    // The local regressions: loaded with the pair (kOk and true), absent from a version-1 file
    // (kOk and false), or why the file was refused because of them.
    learn::LoadError regression_error = learn::LoadError::kOk;
    bool regression_loaded = false;
    // The familiarity likewise (absent from version 1 and 2 files: it starts empty).
    learn::LoadError familiarity_error = learn::LoadError::kOk;
    bool familiarity_loaded = false;
    // A model taught with another divergence power was taken with the build's (its
    // familiarity then starts empty).
    bool power_adopted = false;
    // A model taught with other learning rates (γ, γ+, γ-) learns with the build's from now on
    // (what it learned stays, its familiarity as well).
    bool rates_adopted = false;
    // False when the file under kModelName could not be read or, refused, not be put aside:
    // saving would overwrite it, so the car must not save.
    bool may_save = true;
};

[[nodiscard]] constexpr std::string_view to_string(ModelState s) noexcept {
    switch (s) {
        case ModelState::kLoaded:
            return "loaded";
        case ModelState::kAbsent:
            return "absent";
        case ModelState::kRefused:
            return "refused";
        case ModelState::kUnreadable:
            return "unreadable";
    }
    return "unknown";
}

// The parts of a model file, or why it is not one (kTruncated, kBadMagic, kBadVersion). The
// parts themselves are checked by learn::load_model, load_regression and load_familiarity.
// `regression` is empty in a version-1 file, `familiarity` in versions 1 and 2.
struct PairParts {
    learn::LoadError error = learn::LoadError::kOk;
    std::uint16_t version = 0;
    std::span<const std::byte> steer, throttle, regression, familiarity;
};
[[nodiscard]] inline PairParts split_models(std::span<const std::byte> file) noexcept {
    PairParts p;
    if (file.size() < kPairHeaderBytesV1) {
        p.error = learn::LoadError::kTruncated;
        return p;
    }
    if (std::memcmp(file.data(), kPairMagic.data(), 4) != 0) {
        p.error = learn::LoadError::kBadMagic;
        return p;
    }
    std::uint32_t ns = 0, nt = 0, nr = 0, nf = 0;
    std::memcpy(&p.version, file.data() + 4, 2);
    std::memcpy(&ns, file.data() + 8, 4);
    std::memcpy(&nt, file.data() + 12, 4);
    if (p.version < 1 || p.version > kPairVersion) {
        p.error = learn::LoadError::kBadVersion;
        return p;
    }
    const std::size_t header = p.version == 1 ? kPairHeaderBytesV1 : kPairHeaderBytes;
    if (file.size() < header) {
        p.error = learn::LoadError::kTruncated;
        return p;
    }
    if (p.version >= 2) std::memcpy(&nr, file.data() + 16, 4);
    if (p.version >= 3) std::memcpy(&nf, file.data() + 20, 4);
    if (ns > file.size() || nt > file.size() || nr > file.size() || nf > file.size() ||
        header + std::size_t{ns} + nt + nr + nf != file.size()) {
        p.error = learn::LoadError::kTruncated;
        return p;
    }
    p.steer = file.subspan(header, ns);
    p.throttle = file.subspan(header + ns, nt);
    p.regression = file.subspan(header + ns + nt, nr);
    p.familiarity = file.subspan(header + ns + nt + nr, nf);
    return p;
}

// Why a model file larger than this build's buffer is refused, from its first bytes (`head`,
// what a storage read that overflowed left in the buffer): not a pair file (kBadMagic), a pair
// version this build does not read (kBadVersion), a steering model in another scalar (a float
// model in a fixed build: kScalarMismatch), else kSizeMismatch (larger than any model this build
// makes).
template <num::Real S = config::LearnerScalar>
[[nodiscard]] learn::LoadError oversized_reason(std::span<const std::byte> head) noexcept {
    if (head.size() < kPairHeaderBytes) return learn::LoadError::kSizeMismatch;
    if (std::memcmp(head.data(), kPairMagic.data(), 4) != 0) return learn::LoadError::kBadMagic;
    std::uint16_t version = 0;
    std::uint32_t steer_bytes = 0;
    std::memcpy(&version, head.data() + 4, 2);
    std::memcpy(&steer_bytes, head.data() + 8, 4);
    if (version < 1 || version > kPairVersion) return learn::LoadError::kBadVersion;
    const std::size_t header = version == 1 ? kPairHeaderBytesV1 : kPairHeaderBytes;
    const std::span<const std::byte> steer =
        head.subspan(header, std::min<std::size_t>(steer_bytes, head.size() - header));
    const learn::ModelInfo info = learn::inspect_model(steer);
    const bool parsed = info.version >= learn::kModelVersionOldest &&
                        info.version <= learn::kModelVersion;  // its header was read
    return parsed && info.scalar != learn::scalar_format_of<S>() ? learn::LoadError::kScalarMismatch
                                                                 : learn::LoadError::kSizeMismatch;
}

namespace detail {
// A learner's model from `blob`, refused if its parameters are not the build's (thresholds
// are the program's, not the file's). A file that differs only in the divergence's power and/or
// the learning rates is taken with the build's (`power_adopted`, `rates_adopted`): the power
// weighs the inputs at prediction time and the rates weigh lessons still to come, so what was
// learned is the same (a car taught before the cube, or before the throttle's γ 0.0005, keeps
// its lessons). The caller empties the brain on any refusal.
template <int M, int K, num::Real T>
learn::LoadError load_checked(learn::QHebb<M, K, T>& learner, std::span<const std::byte> blob,
                              learn::ModelScratch<M, K, T>& scratch, const learn::Params& build,
                              bool& power_adopted, bool& rates_adopted) noexcept {
    power_adopted = rates_adopted = false;
    const learn::LoadError e = learn::load_model(learner, blob, scratch);
    if (e != learn::LoadError::kOk) return e;
    const learn::Params& had = learner.params();
    learn::Params file = had;
    file.divergence_power = build.divergence_power;
    file.gamma = build.gamma, file.gamma_positive = build.gamma_positive;
    file.gamma_negative = build.gamma_negative;
    if (!(file == build)) return learn::LoadError::kParamsDiffer;
    power_adopted = had.divergence_power != build.divergence_power;
    rates_adopted = had.gamma != build.gamma || had.gamma_positive != build.gamma_positive ||
                    had.gamma_negative != build.gamma_negative;
    // Both succeed for a build's parameters (they are valid and fit the scalar: Brain::reset).
    if (!learner.set_divergence_power(build.divergence_power) ||
        !learner.set_rates(build.gamma, build.gamma_positive, build.gamma_negative))
        return learn::LoadError::kParamsDiffer;
    return e;
}
}  // namespace detail

// Loads the pair (and the regressions) under `name` into the brain. A file that is there but
// refused (corrupt, another version, other sizes or parameters, any part) is renamed to the first
// free
// "<name>.rejected-<n>" and the learners are left empty; nothing is ever overwritten.
template <hal::Storage S>
PairReport load_models(S& storage, std::string_view name, Brain& b) noexcept {
    PairReport r;
    std::size_t size = 0;
    const hal::Status st = storage.read(name, b.buffer, size);
    if (st == hal::Status::kNotFound) return r;
    learn::LoadError steer_error = learn::LoadError::kOk, throttle_error = learn::LoadError::kOk;
    if (st == hal::Status::kOk) {
        const PairParts parts = split_models({b.buffer.data(), size});
        steer_error = throttle_error = parts.error;
        if (parts.error == learn::LoadError::kOk) {
            bool steer_power = false, throttle_power = false, steer_rates = false,
                 throttle_rates = false;
            steer_error = detail::load_checked(b.steer, parts.steer, b.steer_scratch,
                                               config::learner_params(), steer_power, steer_rates);
            throttle_error =
                detail::load_checked(b.throttle, parts.throttle, b.throttle_scratch,
                                     config::throttle_params(), throttle_power, throttle_rates);
            r.power_adopted = steer_power || throttle_power;
            r.rates_adopted = steer_rates || throttle_rates;
            if (!parts.regression.empty()) {
                r.regression_error = learn::load_regression(b.regression, parts.regression);
                r.regression_loaded = r.regression_error == learn::LoadError::kOk;
            }
            if (!parts.familiarity.empty()) {
                r.familiarity_error = learn::load_familiarity(b.familiarity, parts.familiarity);
                r.familiarity_loaded = r.familiarity_error == learn::LoadError::kOk;
                // Its histograms hold coherences and matches of the other power's votes: the
                // absolute thresholds apply until the person has taught again.
                if (r.familiarity_loaded && r.power_adopted) {
                    b.familiarity.reset();
                    r.familiarity_loaded = false;
                }
            }
        }
        if (steer_error == learn::LoadError::kOk && throttle_error == learn::LoadError::kOk &&
            r.regression_error == learn::LoadError::kOk &&
            r.familiarity_error == learn::LoadError::kOk) {
            r.steer.state = r.throttle.state = ModelState::kLoaded;
            return r;
        }
        r.regression_loaded = r.familiarity_loaded = r.power_adopted = r.rates_adopted = false;
        b.reset();  // one of them may have loaded: a pair or nothing
    } else if (st == hal::Status::kOverflow) {
        steer_error = throttle_error = oversized_reason(b.buffer);  // larger than any we make
        b.reset();
    } else {
        b.reset();
        r.steer.state = r.throttle.state = ModelState::kUnreadable;  // leave it where it is
        r.may_save = false;
        return r;
    }
    r.steer.state = r.throttle.state = ModelState::kRefused;
    r.steer.error = steer_error;
    r.throttle.error = throttle_error;
    r.may_save = false;
    for (int n = 1; n < 1000; ++n) {
        std::array<char, 64> aside{};
        std::snprintf(aside.data(), aside.size(), "%.*s.rejected-%d", static_cast<int>(name.size()),
                      name.data(), n);
        std::size_t ignored = 0;
        std::array<std::byte, 1> probe{};
        if (storage.read(aside.data(), probe, ignored) != hal::Status::kNotFound) continue;
        if (storage.rename(name, aside.data()) == hal::Status::kOk) {
            r.steer.kept_as = r.throttle.kept_as = aside;
            r.may_save = true;
        }
        break;
    }
    return r;
}

// Writes the model file (both models, the regressions and the familiarity) into the brain's
// buffer: the snapshot a background write carries. Returns its size (0 if it does not fit).
inline std::size_t serialise_models(Brain& b) noexcept {
    const std::span<std::byte> out(b.buffer);
    const std::size_t ns = learn::save_model(b.steer, out.subspan(kPairHeaderBytes));
    if (ns == 0) return 0;
    const std::size_t nt = learn::save_model(b.throttle, out.subspan(kPairHeaderBytes + ns));
    if (nt == 0) return 0;
    const std::size_t nr =
        learn::save_regression(b.regression, out.subspan(kPairHeaderBytes + ns + nt));
    if (nr == 0) return 0;
    const std::size_t nf =
        learn::save_familiarity(b.familiarity, out.subspan(kPairHeaderBytes + ns + nt + nr));
    if (nf == 0) return 0;
    std::memset(out.data(), 0, kPairHeaderBytes);
    std::memcpy(out.data(), kPairMagic.data(), 4);
    std::memcpy(out.data() + 4, &kPairVersion, 2);
    const auto ns32 = static_cast<std::uint32_t>(ns), nt32 = static_cast<std::uint32_t>(nt),
               nr32 = static_cast<std::uint32_t>(nr), nf32 = static_cast<std::uint32_t>(nf);
    std::memcpy(out.data() + 8, &ns32, 4);
    std::memcpy(out.data() + 12, &nt32, 4);
    std::memcpy(out.data() + 16, &nr32, 4);
    std::memcpy(out.data() + 20, &nf32, 4);
    return kPairHeaderBytes + ns + nt + nr + nf;
}

}  // namespace solar::drive
