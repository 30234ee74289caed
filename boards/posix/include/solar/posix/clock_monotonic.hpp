// The HAL clock on Linux: CLOCK_MONOTONIC, and absolute sleeps (clock_nanosleep TIMER_ABSTIME).
#pragma once

#include <time.h>

#include <cerrno>

#include "solar/hal/interfaces.hpp"

namespace solar::posix {

// CLOCK_MONOTONIC in nanoseconds: what every Linux device stamps its samples with.
[[nodiscard]] inline hal::StampNs monotonic_ns() noexcept {
    timespec t{};
    ::clock_gettime(CLOCK_MONOTONIC, &t);
    return static_cast<hal::StampNs>(t.tv_sec) * hal::kNsPerS + t.tv_nsec;
}

class ClockMonotonic {
public:
    [[nodiscard]] hal::StampNs now_ns() noexcept { return monotonic_ns(); }
    void sleep_until(hal::StampNs t_ns) noexcept {
        const timespec t{static_cast<time_t>(t_ns / hal::kNsPerS),
                         static_cast<long>(t_ns % hal::kNsPerS)};
        while (::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr) == EINTR) {
        }
    }
};
static_assert(hal::Clock<ClockMonotonic>);

}  // namespace solar::posix
