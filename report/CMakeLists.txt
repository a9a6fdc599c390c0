# The HTML report front end (docs/outputs.md): npm packages pinned by package-lock.json, bundled by
# esbuild (build.mjs) into report-template.html in the build tree, which src/io/report.cc
# fills with a run's data. Without node/npm the build still succeeds; `cotrans run` then
# says that the report is disabled and writes everything else.
#
# Included from the top-level CMakeLists.txt after the library, the tool and the tests.

set(COTRANS_REPORT_TEMPLATE ${CMAKE_CURRENT_BINARY_DIR}/report-template.html)
set(COTRANS_SWEEP_TEMPLATE ${CMAKE_CURRENT_BINARY_DIR}/sweep-template.html)
set(COTRANS_REPORT_NPM_DIR ${CMAKE_CURRENT_BINARY_DIR}/npm)

# The library looks for the template here first when run from the build tree.
set_source_files_properties(${CMAKE_SOURCE_DIR}/src/io/report.cc TARGET_DIRECTORY cotrans_io
  PROPERTIES COMPILE_DEFINITIONS "COTRANS_REPORT_TEMPLATE_BUILD=\"${COTRANS_REPORT_TEMPLATE}\"")
set_source_files_properties(${CMAKE_SOURCE_DIR}/src/io/sweep_report.cc TARGET_DIRECTORY cotrans_lib
  PROPERTIES COMPILE_DEFINITIONS "COTRANS_SWEEP_TEMPLATE_BUILD=\"${COTRANS_SWEEP_TEMPLATE}\"")

# matfile_test reads trajectory.mat back with libmatio itself.
if(TARGET matfile_test AND MATIO_FOUND)
  target_link_libraries(matfile_test PRIVATE PkgConfig::MATIO)
  target_compile_definitions(matfile_test PRIVATE COTRANS_HAVE_MATIO=1)
endif()

find_program(COTRANS_NODE node)
find_program(COTRANS_NPM npm)
if(NOT COTRANS_NODE OR NOT COTRANS_NPM)
  message(STATUS "cotrans: node/npm not found: the HTML report (report.html) is disabled")
  return()
endif()

file(GLOB COTRANS_REPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*)

# npm ci into the build tree (never node_modules in the source tree), re-run when the lock
# file changes. The npm cache (~/.npm) makes repeated installs offline.
add_custom_command(
  OUTPUT ${COTRANS_REPORT_NPM_DIR}/node_modules/.package-lock.json
  COMMAND ${CMAKE_COMMAND} -E make_directory ${COTRANS_REPORT_NPM_DIR}
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/package.json
          ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json ${COTRANS_REPORT_NPM_DIR}
  COMMAND ${COTRANS_NPM} ci --prefix ${COTRANS_REPORT_NPM_DIR} --no-audit --no-fund
          --loglevel=error --prefer-offline
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
  COMMENT "npm ci (report front end: three.js, uPlot, esbuild, playwright-core)"
  VERBATIM)

add_custom_command(
  OUTPUT ${COTRANS_REPORT_TEMPLATE} ${COTRANS_SWEEP_TEMPLATE}
  COMMAND ${COTRANS_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/build.mjs
          --modules ${COTRANS_REPORT_NPM_DIR}/node_modules --out ${COTRANS_REPORT_TEMPLATE}
          --sweep-out ${COTRANS_SWEEP_TEMPLATE}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/build.mjs ${COTRANS_REPORT_SOURCES}
          ${COTRANS_REPORT_NPM_DIR}/node_modules/.package-lock.json
  COMMENT "esbuild: report-template.html, sweep-template.html"
  VERBATIM)

add_custom_target(report_template ALL DEPENDS ${COTRANS_REPORT_TEMPLATE} ${COTRANS_SWEEP_TEMPLATE})
add_dependencies(cotrans report_template)
install(FILES ${COTRANS_REPORT_TEMPLATE} ${COTRANS_SWEEP_TEMPLATE} DESTINATION share/cotrans OPTIONAL)

# Browser test on the folder of a real `cotrans run` (headless Chromium, Debian's package).
if(COTRANS_BUILD_TESTS)
  set(COTRANS_CHROMIUM /usr/bin/chromium CACHE FILEPATH "Chromium used by the report's browser test")
  set(COTRANS_REPORT_TEST_SCENARIO ${CMAKE_SOURCE_DIR}/scenarios/test-short.yaml)
  set(COTRANS_REPORT_PERF_SCENARIO ${CMAKE_SOURCE_DIR}/scenarios/paper.yaml)
  if(NOT EXISTS ${COTRANS_CHROMIUM})
    message(STATUS "cotrans: ${COTRANS_CHROMIUM} not found: report browser test disabled "
                   "(apt-get install chromium)")
  else()
    # The sweep page (sweep.html) on a synthetic sweep folder of a few hundred members drawn
    # from a known rule (src/testing/sweep_fixture.h), and on 10 000 members (label "long").
    add_executable(sweep_fixture ${CMAKE_CURRENT_SOURCE_DIR}/test/sweep_fixture.cc)
    target_include_directories(sweep_fixture PRIVATE ${CMAKE_SOURCE_DIR}/src)
    target_link_libraries(sweep_fixture PRIVATE cotrans_lib cotrans_warnings fmt::fmt
      nlohmann_json::nlohmann_json)
    add_dependencies(sweep_fixture report_template)
    set(sweep_dir ${CMAKE_CURRENT_BINARY_DIR}/test-sweep)
    add_test(NAME sweep_browser_fixture COMMAND sweep_fixture ${sweep_dir} 400)
    set_tests_properties(sweep_browser_fixture PROPERTIES FIXTURES_SETUP sweep_page TIMEOUT 60)
    add_test(NAME sweep_browser_test
      COMMAND ${COTRANS_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/test/sweep_browser_test.mjs
              --modules ${COTRANS_REPORT_NPM_DIR}/node_modules --dir ${sweep_dir}
              --chromium ${COTRANS_CHROMIUM} --max-open-ms 10000)
    # Runs beside other tests: this limit only catches a pathologically slow page; the
    # 10 000-member page is timed alone below.
    set_tests_properties(sweep_browser_test PROPERTIES FIXTURES_REQUIRED sweep_page
      TIMEOUT 180 RESOURCE_LOCK chromium)
    set(sweep_big_dir ${CMAKE_CURRENT_BINARY_DIR}/test-sweep-10000)
    add_test(NAME sweep_browser_10000_fixture COMMAND sweep_fixture ${sweep_big_dir} 10000)
    set_tests_properties(sweep_browser_10000_fixture PROPERTIES FIXTURES_SETUP sweep_page_10000
      LABELS long TIMEOUT 120)
    add_test(NAME sweep_browser_10000_test
      COMMAND ${COTRANS_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/test/sweep_browser_test.mjs
              --modules ${COTRANS_REPORT_NPM_DIR}/node_modules --dir ${sweep_big_dir}
              --chromium ${COTRANS_CHROMIUM} --max-open-ms 2000)
    set_tests_properties(sweep_browser_10000_test PROPERTIES FIXTURES_REQUIRED sweep_page_10000
      LABELS long TIMEOUT 180 RUN_SERIAL TRUE)
    if(NOT EXISTS ${COTRANS_REPORT_TEST_SCENARIO})
      message(STATUS "cotrans: ${COTRANS_REPORT_TEST_SCENARIO} not found: report browser test disabled")
    else()
      set(run_dir ${CMAKE_CURRENT_BINARY_DIR}/test-run)
      add_test(NAME report_browser_run
        COMMAND $<TARGET_FILE:cotrans> run ${COTRANS_REPORT_TEST_SCENARIO} --out ${run_dir} --force --quiet)
      set_tests_properties(report_browser_run PROPERTIES FIXTURES_SETUP report_run TIMEOUT 300)
      # Runs beside other tests: the time limit here only catches a pathologically slow page;
      # the 3 s target is checked on the paper's run below, alone on the machine.
      add_test(NAME report_browser_test
        COMMAND ${COTRANS_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/test/report_browser_test.mjs
                --modules ${COTRANS_REPORT_NPM_DIR}/node_modules --run-dir ${run_dir}
                --chromium ${COTRANS_CHROMIUM} --max-open-ms 10000)
      set_tests_properties(report_browser_test PROPERTIES FIXTURES_REQUIRED report_run
        TIMEOUT 180 RESOURCE_LOCK chromium)
      # A run with every disturbance on: the wind and measured-vs-true plots must be drawn.
      set(disturbed_dir ${CMAKE_CURRENT_BINARY_DIR}/test-run-disturbed)
      add_test(NAME report_browser_disturbed_run
        COMMAND $<TARGET_FILE:cotrans> run ${CMAKE_SOURCE_DIR}/scenarios/test-disturbed.yaml
                --out ${disturbed_dir} --force --quiet)
      set_tests_properties(report_browser_disturbed_run PROPERTIES FIXTURES_SETUP report_disturbed_run TIMEOUT 300)
      add_test(NAME report_browser_disturbed_test
        COMMAND ${COTRANS_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/test/report_browser_test.mjs
                --modules ${COTRANS_REPORT_NPM_DIR}/node_modules --run-dir ${disturbed_dir}
                --chromium ${COTRANS_CHROMIUM} --max-open-ms 10000 --expect disturbed)
      set_tests_properties(report_browser_disturbed_test PROPERTIES FIXTURES_REQUIRED report_disturbed_run
        TIMEOUT 180 RESOURCE_LOCK chromium)
      # The paper's 40 s run must open and play within 3 s (label "long").
      if(EXISTS ${COTRANS_REPORT_PERF_SCENARIO})
        set(perf_dir ${CMAKE_CURRENT_BINARY_DIR}/test-run-paper)
        add_test(NAME report_browser_paper_run
          COMMAND $<TARGET_FILE:cotrans> run ${COTRANS_REPORT_PERF_SCENARIO} --out ${perf_dir} --force --quiet)
        set_tests_properties(report_browser_paper_run PROPERTIES FIXTURES_SETUP report_paper_run
          LABELS long TIMEOUT 600)
        add_test(NAME report_browser_paper_test
          COMMAND ${COTRANS_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/test/report_browser_test.mjs
                  --modules ${COTRANS_REPORT_NPM_DIR}/node_modules --run-dir ${perf_dir}
                  --chromium ${COTRANS_CHROMIUM} --max-open-ms 3000)
        set_tests_properties(report_browser_paper_test PROPERTIES FIXTURES_REQUIRED report_paper_run
          LABELS long TIMEOUT 180 RUN_SERIAL TRUE)
      endif()
    endif()
  endif()
endif()
