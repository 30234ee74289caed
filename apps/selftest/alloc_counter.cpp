// Allocation counting: replaces global operator new, and hooks the malloc family (malloc,
// calloc, realloc, aligned_alloc, memalign, posix_memalign, valloc through glibc's __libc_*
// in plain builds; the sanitizer allocator hooks, which see all of them, under
// AddressSanitizer).
#include "alloc_counter.hpp"

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <new>

namespace {
std::atomic<std::size_t> g_count{0};

// operator new allocates through malloc, which is what is counted.
void* counted_new(std::size_t n) {
    if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
    throw std::bad_alloc();
}
void* counted_new_aligned(std::size_t n, std::align_val_t a) {
    const auto align = static_cast<std::size_t>(a);
    const std::size_t size = ((n == 0 ? 1 : n) + align - 1) / align * align;
    if (void* p = std::aligned_alloc(align, size)) return p;
    throw std::bad_alloc();
}
}  // namespace

#if defined(__SANITIZE_ADDRESS__)
#define SOLAR_HAVE_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SOLAR_HAVE_ASAN 1
#endif
#endif

#ifdef SOLAR_HAVE_ASAN
// Declared here: GCC's runtime exports it but ships no header for it.
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*,
                                                                             std::size_t),
                                                         void (*free_hook)(const volatile void*));
namespace {
void on_malloc(const volatile void*, std::size_t) {
    g_count.fetch_add(1, std::memory_order_relaxed);
}
void on_free(const volatile void*) {}
const int g_hooks = __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free);
}  // namespace
std::size_t solar::test::allocation_count() noexcept {
    (void)g_hooks;
    return g_count.load(std::memory_order_relaxed);
}
#else
extern "C" {
void* __libc_malloc(std::size_t) noexcept;
void* __libc_calloc(std::size_t, std::size_t) noexcept;
void* __libc_realloc(void*, std::size_t) noexcept;
void* __libc_memalign(std::size_t, std::size_t) noexcept;

void* malloc(std::size_t n) noexcept {
    g_count.fetch_add(1, std::memory_order_relaxed);
    return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t m) noexcept {
    g_count.fetch_add(1, std::memory_order_relaxed);
    return __libc_calloc(n, m);
}
void* realloc(void* p, std::size_t n) noexcept {
    g_count.fetch_add(1, std::memory_order_relaxed);
    return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t a, std::size_t n) noexcept {
    g_count.fetch_add(1, std::memory_order_relaxed);
    return __libc_memalign(a, n);
}
void* memalign(std::size_t a, std::size_t n) noexcept {
    g_count.fetch_add(1, std::memory_order_relaxed);
    return __libc_memalign(a, n);
}
int posix_memalign(void** p, std::size_t a, std::size_t n) noexcept {
    g_count.fetch_add(1, std::memory_order_relaxed);
    if (a < sizeof(void*) || (a & (a - 1)) != 0) return EINVAL;
    *p = __libc_memalign(a, n);
    return *p ? 0 : ENOMEM;
}
void* valloc(std::size_t n) noexcept {
    g_count.fetch_add(1, std::memory_order_relaxed);
    return __libc_memalign(4096, n);
}
}
std::size_t solar::test::allocation_count() noexcept {
    return g_count.load(std::memory_order_relaxed);
}
#endif

void* operator new(std::size_t n) {
    return counted_new(n);
}
void* operator new[](std::size_t n) {
    return counted_new(n);
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
    try {
        return counted_new(n);
    } catch (...) {
        return nullptr;
    }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
    try {
        return counted_new(n);
    } catch (...) {
        return nullptr;
    }
}
void* operator new(std::size_t n, std::align_val_t a) {
    return counted_new_aligned(n, a);
}
void* operator new[](std::size_t n, std::align_val_t a) {
    return counted_new_aligned(n, a);
}
void operator delete(void* p) noexcept {
    std::free(p);
}
void operator delete[](void* p) noexcept {
    std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
    std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
    std::free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
    std::free(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
    std::free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
    std::free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
    std::free(p);
}
