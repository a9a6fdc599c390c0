cmake_minimum_required(VERSION 3.25)
project(cotrans VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(COTRANS_WERROR "Treat warnings as errors" OFF)
option(COTRANS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(COTRANS_NATIVE "Optimise for the build machine (-march=native)" OFF)
option(COTRANS_BUILD_TESTS "Build the unit tests" ON)
option(COTRANS_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(COTRANS_BUILD_PYTHON "Build the Python package (when pybind11 is found)" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(MATIO IMPORTED_TARGET matio)

add_library(cotrans_warnings INTERFACE)
target_compile_options(cotrans_warnings INTERFACE -Wall -Wextra -Wpedantic)
if(COTRANS_WERROR)
  target_compile_options(cotrans_warnings INTERFACE -Werror)
endif()
# GCC 12 at -O2/-O3 reports a false -Wrestrict inside libstdc++'s std::string
# (GCC bug 105329), on code that only concatenates strings.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(cotrans_warnings INTERFACE -Wno-restrict)
endif()
if(COTRANS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # GCC 12's -Wmaybe-uninitialized misfires on sanitizer-instrumented code, e.g. inside
  # libstdc++'s std::regex compiler (a known GCC 12 false positive). The Release build keeps it.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
endif()
if(COTRANS_NATIVE)
  add_compile_options(-march=native)
  # GCC 12's own AVX-512 intrinsics headers, reached from Eigen's matrix products, raise
  # -Wmaybe-uninitialized false positives under -march=native (docs/benchmarks.md).
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
endif()

# Git commit for provenance in summary.json: written at configure time, and again at every
# build (cotrans_version), so that an incremental build reports the commit it was built from.
set(COTRANS_VERSION_ARGS -DSRC=${CMAKE_SOURCE_DIR} -DIN=${CMAKE_SOURCE_DIR}/cmake/version.h.in
  -DOUT=${CMAKE_BINARY_DIR}/generated/cotrans/version.h -DPROJECT_VERSION=${PROJECT_VERSION})
execute_process(COMMAND ${CMAKE_COMMAND} ${COTRANS_VERSION_ARGS} -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake)
add_custom_target(cotrans_version
  COMMAND ${CMAKE_COMMAND} ${COTRANS_VERSION_ARGS} -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/cotrans/version.h
  COMMENT "cotrans: the git commit for provenance" VERBATIM)

include(GNUInstallDirs)

# The libraries, globbed by folder so that a new file lands in the right one:
#   cotrans_core (cotrans::core): everything in src/ outside src/io/ and src/testing/: the
#     plant, references, controllers, simulation. Eigen and Boost headers (public), fmt;
#     no files, no YAML, no CLI.
#   cotrans_io (cotrans::io): src/io/: scenario files, CSV, MAT, JSON, report, figures.
# cotrans_lib links both, for the tool, the tests and the benchmarks.
# Two internal, header-only targets (never installed) name what reaches past the public API:
#   cotrans_perf: src/perf/, the measurement set-up shared by `cotrans bench` and bench/;
#   cotrans_internal: the private headers of cotrans_core (src/*.h, e.g. lcp.h), for the
#     benchmarks that time a private piece on its own.
file(GLOB_RECURSE COTRANS_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*.cc)
list(FILTER COTRANS_CORE_SOURCES EXCLUDE REGEX "_test\\.cc$")
list(FILTER COTRANS_CORE_SOURCES EXCLUDE REGEX "/src/(io|testing|perf)/")
file(GLOB_RECURSE COTRANS_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/io/*.cc)
list(FILTER COTRANS_IO_SOURCES EXCLUDE REGEX "_test\\.cc$")

add_library(cotrans_core ${COTRANS_CORE_SOURCES})
add_library(cotrans::core ALIAS cotrans_core)
set_target_properties(cotrans_core PROPERTIES OUTPUT_NAME cotrans_core EXPORT_NAME core
  POSITION_INDEPENDENT_CODE ON)
target_compile_features(cotrans_core PUBLIC cxx_std_20)
target_include_directories(cotrans_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(cotrans_core PUBLIC Eigen3::Eigen Boost::headers
  PRIVATE $<BUILD_INTERFACE:cotrans_warnings> fmt::fmt)

add_library(cotrans_io ${COTRANS_IO_SOURCES})
add_library(cotrans::io ALIAS cotrans_io)
add_dependencies(cotrans_io cotrans_version)  # its provenance includes version.h
set_target_properties(cotrans_io PROPERTIES OUTPUT_NAME cotrans_io EXPORT_NAME io
  POSITION_INDEPENDENT_CODE ON)
# Its headers include each other as "io/x.h": installed under include/cotrans/io/.
target_include_directories(cotrans_io PUBLIC
  $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/src>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/cotrans>)
target_link_libraries(cotrans_io PUBLIC cotrans_core fmt::fmt nlohmann_json::nlohmann_json
  PRIVATE $<BUILD_INTERFACE:cotrans_warnings> yaml-cpp)
if(MATIO_FOUND)
  # libmatio is opened on first use (dlopen), not linked: HDF5, libcurl and their TLS and
  # Kerberos libraries behind it cost every cotrans process ~18 ms of CPU before main()
  # (docs/benchmarks.md, "Process start-up"). Its header gives the types; the run-time
  # library is found by its soname, read here from the library the build would link.
  find_library(COTRANS_MATIO_LIBRARY NAMES matio HINTS ${MATIO_LIBRARY_DIRS})
  set(COTRANS_MATIO_SONAME "")
  if(COTRANS_MATIO_LIBRARY AND CMAKE_OBJDUMP)
    execute_process(COMMAND ${CMAKE_OBJDUMP} -p ${COTRANS_MATIO_LIBRARY}
      OUTPUT_VARIABLE _cotrans_matio_dump ERROR_QUIET)
    if(_cotrans_matio_dump MATCHES "SONAME +([^ \t\r\n]+)")
      set(COTRANS_MATIO_SONAME "${CMAKE_MATCH_1}")
    endif()
  endif()
  if(NOT COTRANS_MATIO_SONAME)
    set(COTRANS_MATIO_SONAME "libmatio.so")
  endif()
  message(STATUS "cotrans: libmatio loaded at run time as ${COTRANS_MATIO_SONAME}")
  target_include_directories(cotrans_io PRIVATE ${MATIO_INCLUDE_DIRS})
  target_link_libraries(cotrans_io PRIVATE ${CMAKE_DL_LIBS})
  target_compile_definitions(cotrans_io PRIVATE COTRANS_HAVE_MATIO=1
    COTRANS_MATIO_SONAME="${COTRANS_MATIO_SONAME}")
endif()
# The data files (plot.py, the report template) are found at run time beside the executable
# (<exe>/../share/cotrans: an installed tree; <exe>/share/cotrans: the build tree, staged
# below), then under the configured install prefix. Nothing points into the source tree.
target_compile_definitions(cotrans_io PRIVATE
  COTRANS_INSTALL_DATADIR="${CMAKE_INSTALL_FULL_DATADIR}/cotrans")
configure_file(${CMAKE_SOURCE_DIR}/scripts/plot.py
  ${CMAKE_BINARY_DIR}/share/cotrans/scripts/plot.py COPYONLY)

add_library(cotrans_lib INTERFACE)
target_link_libraries(cotrans_lib INTERFACE cotrans_core cotrans_io)
target_include_directories(cotrans_lib INTERFACE ${CMAKE_SOURCE_DIR}/src)

# Measurement set-up (src/perf/fixture.h: teams, controller fixtures, timed flights) on the
# public API. In the product's tree rather than bench/ because `cotrans bench` needs it and a
# product must not include from the benchmark folder; the Google Benchmark suite links it too,
# so both tools time the same set-up.
add_library(cotrans_perf INTERFACE)
target_include_directories(cotrans_perf INTERFACE ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(cotrans_perf INTERFACE cotrans_core)

# The private headers of cotrans_core, said out loud: only a benchmark of a private piece
# (bench/plant_bench.cc times the tension LCP of src/lcp.h alone) links this.
add_library(cotrans_internal INTERFACE)
target_include_directories(cotrans_internal INTERFACE ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(cotrans_internal INTERFACE cotrans_core)

# The scenario `cotrans run` runs with no arguments, built into the binary.
set(COTRANS_BUILTIN_SCENARIO_NAME paper)
if(NOT EXISTS ${CMAKE_SOURCE_DIR}/scenarios/paper.yaml)
  set(COTRANS_BUILTIN_SCENARIO_NAME paper-printed)
endif()
set(COTRANS_BUILTIN_SCENARIO_FILE ${CMAKE_SOURCE_DIR}/scenarios/${COTRANS_BUILTIN_SCENARIO_NAME}.yaml)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${COTRANS_BUILTIN_SCENARIO_FILE})
file(READ ${COTRANS_BUILTIN_SCENARIO_FILE} COTRANS_BUILTIN_SCENARIO_TEXT)
configure_file(cmake/builtin_scenario.cc.in ${CMAKE_BINARY_DIR}/generated/builtin_scenario.cc @ONLY)

# The command-line tool.
file(GLOB COTRANS_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/apps/cotrans/*.cc)
list(FILTER COTRANS_APP_SOURCES EXCLUDE REGEX "_test\\.cc$")
add_executable(cotrans ${COTRANS_APP_SOURCES} ${CMAKE_BINARY_DIR}/generated/builtin_scenario.cc)
target_include_directories(cotrans PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(cotrans PRIVATE cotrans_lib cotrans_perf cotrans_warnings CLI11::CLI11 fmt::fmt
  nlohmann_json::nlohmann_json yaml-cpp)

# The package: `find_package(cotrans)` gives cotrans::core and cotrans::io (examples/embed).
install(TARGETS cotrans)
install(TARGETS cotrans_core cotrans_io EXPORT cotransTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/cotrans DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
  FILES_MATCHING PATTERN "*.h")
install(FILES ${CMAKE_BINARY_DIR}/generated/cotrans/version.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cotrans)
install(DIRECTORY src/io/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cotrans/io
  FILES_MATCHING PATTERN "*.h")
set(COTRANS_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/cotrans)
install(EXPORT cotransTargets NAMESPACE cotrans:: DESTINATION ${COTRANS_CMAKE_DIR})
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/cotransConfig.cmake.in
  ${CMAKE_BINARY_DIR}/cotransConfig.cmake INSTALL_DESTINATION ${COTRANS_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/cotransConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/cotransConfig.cmake ${CMAKE_BINARY_DIR}/cotransConfigVersion.cmake
  DESTINATION ${COTRANS_CMAKE_DIR})
install(DIRECTORY scenarios/ DESTINATION ${CMAKE_INSTALL_DATADIR}/cotrans/scenarios)
install(DIRECTORY scripts/ DESTINATION ${CMAKE_INSTALL_DATADIR}/cotrans/scripts
  USE_SOURCE_PERMISSIONS FILES_MATCHING PATTERN "*.py")
install(DIRECTORY sweeps/ DESTINATION ${CMAKE_INSTALL_DATADIR}/cotrans/sweeps)

if(COTRANS_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  # One test executable per *_test.cc, beside the code it tests.
  file(GLOB_RECURSE COTRANS_TESTS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*_test.cc
       ${CMAKE_SOURCE_DIR}/apps/*_test.cc)
  foreach(test_src ${COTRANS_TESTS})
    get_filename_component(test_name ${test_src} NAME_WE)
    add_executable(${test_name} ${test_src})
    target_include_directories(${test_name} PRIVATE ${CMAKE_SOURCE_DIR}/src)
    target_link_libraries(${test_name} PRIVATE cotrans_lib cotrans_warnings GTest::gtest_main
      GTest::gmock fmt::fmt nlohmann_json::nlohmann_json yaml-cpp)
    target_compile_definitions(${test_name} PRIVATE
      COTRANS_CLI="$<TARGET_FILE:cotrans>" COTRANS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
    add_dependencies(${test_name} cotrans)
    # Tests in a file ending in _long_test.cc run long closed loops: label "long", skipped under sanitizers.
    if(test_name MATCHES "_long_test$")
      gtest_discover_tests(${test_name} PROPERTIES LABELS long DISCOVERY_TIMEOUT 60)
    else()
      gtest_discover_tests(${test_name} DISCOVERY_TIMEOUT 60)
    endif()
  endforeach()
  # An outside consumer: install into a temporary prefix, then configure, build and run
  # examples/embed against it with find_package(cotrans), compiling every installed header
  # on its own on the way.
  add_test(NAME embed_installed_package COMMAND ${CMAKE_COMMAND}
    -DCOTRANS_BUILD_DIR=${CMAKE_BINARY_DIR} -DEMBED_SOURCE_DIR=${CMAKE_SOURCE_DIR}/examples/embed
    -DWORK_DIR=${CMAKE_BINARY_DIR}/embed-test -DGENERATOR=${CMAKE_GENERATOR}
    -DCXX=${CMAKE_CXX_COMPILER} -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
    -P ${CMAKE_SOURCE_DIR}/cmake/test_embed.cmake)
  set_tests_properties(embed_installed_package PROPERTIES LABELS install TIMEOUT 1200)
  # The shipped flights against their golden fingerprints (tests/golden/golden.py): a
  # refactoring keeps them bit-identical; a deliberate change rewrites them with --write.
  # Debian's interpreter (its pytest), as for the Python package.
  if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter QUIET)
  if(Python3_Interpreter_FOUND)
    add_test(NAME golden_shipped_flights COMMAND ${Python3_EXECUTABLE}
      ${CMAKE_SOURCE_DIR}/tests/golden/golden.py --cli $<TARGET_FILE:cotrans> --check)
    add_test(NAME golden_comparison COMMAND ${Python3_EXECUTABLE} -m pytest -q
      -p no:cacheprovider ${CMAKE_SOURCE_DIR}/tests/golden/golden_test.py)
    set_tests_properties(golden_shipped_flights PROPERTIES TIMEOUT 1200)
  endif()
endif()

# The Python package (python/). Not in the sanitizer build: an ASan-instrumented extension
# needs the ASan runtime loaded first into an uninstrumented interpreter (LD_PRELOAD), and it
# would then also instrument numpy, pandas and every Dask worker process the tests start;
# the C++ under the bindings is covered by the C++ tests there (docs/python.md, "Tests").
if(COTRANS_BUILD_PYTHON AND NOT COTRANS_SANITIZE)
  add_subdirectory(python)
elseif(COTRANS_BUILD_PYTHON)
  message(STATUS "cotrans: Python package skipped in the sanitizer build (docs/python.md, Tests)")
endif()

if(COTRANS_BUILD_BENCH AND EXISTS ${CMAKE_SOURCE_DIR}/bench/CMakeLists.txt)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  endif()
endif()

# The HTML report front end (npm + esbuild) and its browser test.
if(EXISTS ${CMAKE_SOURCE_DIR}/report/CMakeLists.txt)
  add_subdirectory(report)
endif()
