// Entry point of cotrans_bench. This is the one translation unit that includes
// testing/alloc_guard.h, which wraps malloc for the "allocs/iter" counters.
#include <benchmark/benchmark.h>

#include "bench_util.h"
#include "testing/alloc_guard.h"

namespace cotrans::bench {
long heap_allocations() { return cotrans::testing::g_heap_allocations.load(); }
}  // namespace cotrans::bench

BENCHMARK_MAIN();
