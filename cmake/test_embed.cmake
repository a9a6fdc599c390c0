# ctest embed_installed_package (cmake -P): the build tree installed into a temporary prefix,
# then examples/embed configured against that prefix alone with find_package(cotrans),
# every installed header compiled on its own, the program built and run.
# Inputs: COTRANS_BUILD_DIR EMBED_SOURCE_DIR WORK_DIR GENERATOR CXX BUILD_TYPE.
function(step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "embed: ${what} failed (${rc}):\n${out}\n${err}")
  endif()
  message(STATUS "embed: ${what}: ok")
  set(STEP_OUTPUT "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)
step("install" ${CMAKE_COMMAND} --install ${COTRANS_BUILD_DIR} --prefix ${prefix})
# The installed package must not point back into the source or build tree.
file(GLOB_RECURSE cmake_files ${prefix}/lib*/cmake/cotrans/*.cmake)
get_filename_component(source_dir ${EMBED_SOURCE_DIR}/../.. ABSOLUTE)
foreach(f ${cmake_files})
  file(READ ${f} text)
  foreach(tree ${source_dir} ${COTRANS_BUILD_DIR})
    string(FIND "${text}" "${tree}" at)
    if(NOT at EQUAL -1)
      message(FATAL_ERROR "embed: ${f} refers to ${tree}")
    endif()
  endforeach()
endforeach()
step("configure" ${CMAKE_COMMAND} -S ${EMBED_SOURCE_DIR} -B ${WORK_DIR}/build -G ${GENERATOR}
  -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_BUILD_TYPE=${BUILD_TYPE} -DCMAKE_PREFIX_PATH=${prefix}
  -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF -DCOTRANS_EMBED_CHECK_HEADERS=ON)
step("build" ${CMAKE_COMMAND} --build ${WORK_DIR}/build)
step("run" ${WORK_DIR}/build/embed ${prefix}/share/cotrans/scenarios/paper.yaml)
message(STATUS "${STEP_OUTPUT}")
