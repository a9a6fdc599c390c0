# The Google Benchmark suite (docs/benchmarks.md). Built by the top CMakeLists.txt
# when COTRANS_BUILD_BENCH is ON and Google Benchmark is found (Debian: libbenchmark-dev).
#   ninja -C build cotrans_bench && build/cotrans_bench [--benchmark_filter=REGEX]
# The set-up is cotrans_perf's src/perf/fixture.h, shared with `cotrans bench`
# (apps/cotrans/bench.cc); the LCP benchmark reaches the private src/lcp.h through the explicit
# cotrans_internal target. Everything else here uses the public headers only.
file(GLOB COTRANS_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(cotrans_bench ${COTRANS_BENCH_SOURCES})
target_include_directories(cotrans_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(cotrans_bench PRIVATE cotrans_lib cotrans_perf cotrans_internal cotrans_warnings
  benchmark::benchmark)
target_compile_definitions(cotrans_bench PRIVATE COTRANS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
set_target_properties(cotrans_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
