// Counts heap allocations (operator new and malloc family) so tests can demand zero.
#pragma once

#include <cstddef>

namespace solar::test {

// Number of allocations since the process started (all threads).
std::size_t allocation_count() noexcept;

// Counts allocations made during its lifetime.
class AllocationScope {
public:
    AllocationScope() noexcept : start_(allocation_count()) {}
    [[nodiscard]] std::size_t count() const noexcept { return allocation_count() - start_; }

private:
    std::size_t start_;
};

}  // namespace solar::test
