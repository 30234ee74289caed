// Semihosting (Arm's debug-host calls, which qemu serves): SYS_WRITE0 and SYS_EXIT.
#include <cstdint>

#include "solar/mps2/board.hpp"

namespace {
constexpr int kSysWrite0 = 0x04, kSysExit = 0x18;
constexpr std::uint32_t kApplicationExit = 0x20026, kRunTimeError = 0x20023;

int semihost(int op, const void* arg) noexcept {
    register int r0 asm("r0") = op;
    register const void* r1 asm("r1") = arg;
    asm volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}
}  // namespace

void solar::mps2::write(const char* text) noexcept {
    semihost(kSysWrite0, text);
}

void solar::mps2::write_u64(std::uint64_t value) noexcept {
    char digits[21];
    int n = 20;
    digits[n] = '\0';
    do {
        digits[--n] = static_cast<char>('0' + value % 10);
        value /= 10;
    } while (value != 0);
    write(digits + n);
}

void solar::mps2::exit(bool ok) noexcept {
    // On 32-bit Arm the reason is passed in r1 itself.
    semihost(kSysExit, reinterpret_cast<const void*>(ok ? kApplicationExit : kRunTimeError));
    for (;;) {
    }
}
