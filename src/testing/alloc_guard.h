#pragma once
// Heap-allocation counter for the tests that prove "no allocation inside a step" (STYLE.md,
// "Allocate once; prove it"). Test code only, not part of the library.
//
// THIS HEADER DEFINES the process's global allocation functions (malloc, calloc, realloc,
// aligned_alloc, or operator new/delete under AddressSanitizer), not only declares them.
// Include it in exactly ONE translation unit per executable: a test's own foo_test.cc (every
// *_test.cc is its own executable, see CMakeLists.txt), never from another header, a second
// .cc of the same executable, or library code. A second inclusion in one executable is a
// link error (multiple definition of `malloc` / `operator new`).
//
// What is counted: Eigen's dynamic matrices allocate with malloc, not operator new, so in a
// normal build the malloc family itself is wrapped (libstdc++'s operator new calls malloc,
// so every `new` is counted too). Under AddressSanitizer, whose runtime owns malloc, global
// operator new is replaced instead and Eigen's allocations are not seen: kCountsMalloc is
// then false, and a test whose claim rests on Eigen skips or narrows its check.
//
// Use: EXPECT_EQ(count_allocations([&] { step(...); }), 0), after
// ASSERT_TRUE(allocation_counter_works()) so that the guard is shown to be able to fail.
#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>
#include <vector>

#include <Eigen/Core>

namespace cotrans::testing {

/// Every allocation since the program started (relaxed: the tests are single-threaded).
inline std::atomic<long> g_heap_allocations{0};

#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kCountsMalloc = false;
#else
inline constexpr bool kCountsMalloc = true;
#endif

/// Heap allocations made while f() runs.
template <class F>
long count_allocations(F&& f) {
  const long before = g_heap_allocations.load();
  f();
  return g_heap_allocations.load() - before;
}

/// Where allocation_counter_works() lets its pointers escape, so that no allocation is elided.
inline void* volatile g_allocation_sink = nullptr;

/// True when the counter sees a std::vector's allocation and, when kCountsMalloc, an Eigen
/// vector's: the check each allocation guard makes before trusting a zero.
inline bool allocation_counter_works() {
  const long n_std = count_allocations([] {
    std::vector<double> v(static_cast<std::size_t>(8 + g_heap_allocations.load() % 3), 1.0);
    g_allocation_sink = v.data();
  });
  const long n_eigen = count_allocations([] {
    Eigen::VectorXd v = Eigen::VectorXd::Constant(17 + g_heap_allocations.load() % 3, 1.0);
    g_allocation_sink = v.data();
  });
  return n_std > 0 && (!kCountsMalloc || n_eigen > 0);
}

}  // namespace cotrans::testing

#if defined(__SANITIZE_ADDRESS__)
// noinline: an inlined replacement delete next to a `new` site trips -Wmismatched-new-delete
// in GCC 12.
__attribute__((noinline)) void* operator new(std::size_t size) {
  cotrans::testing::g_heap_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
__attribute__((noinline)) void* operator new[](std::size_t size) { return operator new(size); }
__attribute__((noinline)) void operator delete(void* p) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete[](void* p) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete(void* p, std::size_t) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
#else
// glibc's own entry points; free() is left alone (it releases what these return).
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void* malloc(std::size_t size) noexcept {
  cotrans::testing::g_heap_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) noexcept {
  cotrans::testing::g_heap_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  cotrans::testing::g_heap_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  cotrans::testing::g_heap_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(alignment, size);
}
}
#endif
