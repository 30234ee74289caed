// Start-up for the MPS2 AN385: the vector table, the reset handler (copy .data, zero .bss, run
// the static constructors, start SysTick, call the program's solar_main).
#include <cstdint>
#include <cstring>

#include "solar/mps2/board.hpp"

extern "C" {
extern std::uint32_t __data_start, __data_end, __data_load, __bss_start, __bss_end, __stack_top;
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();
int solar_main();  // the program (apps/mcu)
void solar_reset();
void solar_fault();
}

namespace {
auto& reg(std::uint32_t address) {
    return *reinterpret_cast<volatile std::uint32_t*>(address);  // memory-mapped register
}
constexpr std::uint32_t kSysTickCtrl = 0xE000E010, kSysTickLoad = 0xE000E014,
                        kSysTickVal = 0xE000E018;
constexpr std::uint32_t kReload = 0x00FFFFFF;
}  // namespace

extern "C" void solar_fault() {
    solar::mps2::write("FAIL fault: the CPU took an exception\n");
    solar::mps2::exit(false);
}

extern "C" void solar_reset() {
    std::memcpy(&__data_start, &__data_load,
                static_cast<std::size_t>(reinterpret_cast<char*>(&__data_end) -
                                         reinterpret_cast<char*>(&__data_start)));
    std::memset(&__bss_start, 0,
                static_cast<std::size_t>(reinterpret_cast<char*>(&__bss_end) -
                                         reinterpret_cast<char*>(&__bss_start)));
    for (auto* f = __init_array_start; f != __init_array_end; ++f) (*f)();
    reg(kSysTickLoad) = kReload;
    reg(kSysTickVal) = 0;
    reg(kSysTickCtrl) = 0x5;  // enable, no interrupt, CPU clock
    solar::mps2::exit(solar_main() == 0);
}

std::uint32_t solar::mps2::systick() noexcept {
    return reg(kSysTickVal);
}

// Cortex-M vector table: the initial stack pointer, then the handlers (16 system entries).
using Handler = void (*)();
extern "C" __attribute__((section(".vectors"), used)) const Handler solar_vectors[16] = {
    reinterpret_cast<Handler>(&__stack_top),  // initial SP
    solar_reset,                              // reset
    solar_fault,                              // NMI
    solar_fault,                              // hard fault
    solar_fault,                              // memory management
    solar_fault,                              // bus fault
    solar_fault,                              // usage fault
    nullptr,
    nullptr,
    nullptr,
    nullptr,
    solar_fault,  // SVCall
    solar_fault,  // debug monitor
    nullptr,
    solar_fault,  // PendSV
    solar_fault,  // SysTick (its interrupt is off)
};
