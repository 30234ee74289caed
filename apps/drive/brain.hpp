// The drive app's learning state in one fixed-size object (statically allocated by the
// program), and its persistence through the board's Storage: load at boot, save atomically,
// and keep a refused model file aside under another name instead of overwriting it.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdio>
#include <span>
#include <string_view>

#include "drive/config.hpp"
#include "solar/hal/interfaces.hpp"

namespace solar::drive {

inline constexpr std::string_view kModelName = "drive.model";
inline constexpr std::string_view kSteerModelName = "steer.sqhb";
inline constexpr std::string_view kThrottleModelName = "throttle.sqhb";

struct Brain {
    static constexpr std::size_t kBufferBytes =
        std::max(learn::model_bytes<config::kInputs, config::kSteerChannels, config::Scalar>(),
                 learn::model_bytes<config::kInputs, config::kThrottleChannels, config::Scalar>());

    config::Features features;
    config::SteerLearner steer;
    config::ThrottleLearner throttle;
    config::SteerRegression regression{config::regression_params()};
    learn::ModelScratch<config::kInputs, config::kSteerChannels, config::Scalar> steer_scratch;
    learn::ModelScratch<config::kInputs, config::kThrottleChannels, config::Scalar>
        throttle_scratch;
    std::array<std::byte, kBufferBytes> buffer{};

    Brain() noexcept { reset(); }
    // An empty model: what a car without a (usable) model file starts with.
    void reset() noexcept {
        steer.reset(config::learner_params());
        throttle.reset(config::throttle_params());
        regression.reset();
    }
};

enum class ModelState : std::uint8_t { kLoaded, kAbsent, kRefused, kUnreadable };

struct ModelReport {
    ModelState state = ModelState::kAbsent;
    learn::LoadError error = learn::LoadError::kOk;  // why it was refused
    std::array<char, 64> kept_as{};                  // where a refused file was put aside
    [[nodiscard]] std::string_view kept_name() const noexcept { return kept_as.data(); }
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

// Loads `name` into `learner`. A file that is there but refused (corrupt, another version,
// other sizes) is renamed to the first free "<name>.rejected-<n>" and the learner is left
// empty; nothing is ever overwritten.
template <hal::Storage S, int M, int K, num::Real T>
ModelReport load_model_file(S& storage, std::string_view name, learn::QHebb<M, K, T>& learner,
                            learn::ModelScratch<M, K, T>& scratch,
                            std::span<std::byte> buffer) noexcept {
    ModelReport r;
    std::size_t size = 0;
    const hal::Status st = storage.read(name, buffer, size);
    if (st == hal::Status::kNotFound) return r;
    if (st == hal::Status::kOk) {
        r.error =
            learn::load_model(learner, std::span<const std::byte>(buffer.data(), size), scratch);
        if (r.error == learn::LoadError::kOk) {
            r.state = ModelState::kLoaded;
            return r;
        }
    } else if (st == hal::Status::kOverflow) {
        r.error = learn::LoadError::kSizeMismatch;  // larger than any model of this build
    } else {
        r.state = ModelState::kUnreadable;  // an I/O error: leave the file where it is
        return r;
    }
    r.state = ModelState::kRefused;
    for (int n = 1; n < 1000; ++n) {
        std::array<char, 64> aside{};
        std::snprintf(aside.data(), aside.size(), "%.*s.rejected-%d", static_cast<int>(name.size()),
                      name.data(), n);
        std::size_t ignored = 0;
        std::array<std::byte, 1> probe{};
        if (storage.read(aside.data(), probe, ignored) != hal::Status::kNotFound) continue;
        if (storage.rename(name, aside.data()) == hal::Status::kOk) r.kept_as = aside;
        break;
    }
    return r;
}

template <hal::Storage S, int M, int K, num::Real T>
hal::Status save_model_file(S& storage, std::string_view name, const learn::QHebb<M, K, T>& learner,
                            std::span<std::byte> buffer) noexcept {
    const std::size_t n = learn::save_model(learner, buffer);
    if (n == 0) return hal::Status::kOverflow;
    return storage.write(name, std::span<const std::byte>(buffer.data(), n));
}

}  // namespace solar::drive
