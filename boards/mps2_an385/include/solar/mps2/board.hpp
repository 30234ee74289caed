// MPS2 AN385 (Cortex-M3) board support for the bare-metal build: text out and exit through
// semihosting, and an instruction counter from SysTick.
#pragma once

#include <cstdint>

namespace solar::mps2 {

// Text to the host's standard output (semihosting SYS_WRITE0; no C library I/O, no heap).
void write(const char* text) noexcept;
void write_u64(std::uint64_t value) noexcept;
// Ends the program: qemu-system-arm exits with status 0 (ok) or 1.
[[noreturn]] void exit(bool ok) noexcept;

// SysTick's 24-bit down-counter at the CPU clock, 25 MHz (40 ns a tick). Under qemu -icount
// shift=0 an instruction takes 1 ns of virtual time, so ticks x 40 counts instructions (to 40).
std::uint32_t systick() noexcept;
// Ticks from one reading to a later one: exact for intervals below 2^24 ticks (0.67 s, 670
// million instructions), across one wrap of the counter.
[[nodiscard]] constexpr std::uint32_t ticks_between(std::uint32_t from, std::uint32_t to) noexcept {
    return (from - to) & 0x00FFFFFFu;
}
inline constexpr std::uint64_t kNsPerTick = 40;

}  // namespace solar::mps2
