# The Python package: the pybind11 extension cotrans._cotrans plus the pure-Python package
# python/cotrans/, laid out together in <build>/python/ (PYTHONPATH=<build>/python) and
# installed into the Debian dist-packages folder of the install prefix.
#
# The interpreter is Debian's /usr/bin/python3 unless Python_EXECUTABLE says otherwise: its
# packages (numpy, pandas, distributed, pytest) are the ones the package and its tests use.
if(NOT Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the cotrans package")
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3.9 COMPONENTS Interpreter Development.Module QUIET)
if(Python_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(STATUS "cotrans: Python package not built (needs pybind11-dev and python3-dev)")
  return()
endif()
message(STATUS "cotrans: Python package for ${Python_EXECUTABLE} (${Python_VERSION})")

# The shipped scenarios, embedded for Scenario.builtin(name).
file(GLOB _py_scenarios CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/scenarios/*.yaml)
set(COTRANS_PY_BUILTINS "")
foreach(f ${_py_scenarios})
  get_filename_component(_stem ${f} NAME_WE)
  file(READ ${f} _text)
  string(APPEND COTRANS_PY_BUILTINS "    {\"${_stem}\", R\"cotrans_builtin(${_text})cotrans_builtin\"},\n")
endforeach()
configure_file(builtin_scenarios.cc.in ${CMAKE_CURRENT_BINARY_DIR}/builtin_scenarios.cc @ONLY)

# The library goes into a shared object: position-independent code.
foreach(_lib cotrans_core cotrans_io)
  if(TARGET ${_lib})
    set_property(TARGET ${_lib} PROPERTY POSITION_INDEPENDENT_CODE ON)
  endif()
endforeach()

file(GLOB _py_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
pybind11_add_module(_cotrans MODULE ${_py_sources} ${CMAKE_CURRENT_BINARY_DIR}/builtin_scenarios.cc)
target_include_directories(_cotrans PRIVATE ${CMAKE_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(_cotrans PRIVATE cotrans_lib cotrans_warnings fmt::fmt
  nlohmann_json::nlohmann_json yaml-cpp)
set(COTRANS_PYTHON_BUILD_DIR ${CMAKE_BINARY_DIR}/python CACHE INTERNAL "")
set_target_properties(_cotrans PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${COTRANS_PYTHON_BUILD_DIR}/cotrans)

# The pure-Python package beside it (copied at configure time; an edit re-runs the copy).
file(GLOB _py_package CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/cotrans
  ${CMAKE_CURRENT_SOURCE_DIR}/cotrans/*.py)
foreach(f ${_py_package})
  configure_file(cotrans/${f} ${COTRANS_PYTHON_BUILD_DIR}/cotrans/${f} COPYONLY)
endforeach()

# Install: <prefix>/lib/python3/dist-packages for /usr (Debian's own packages), else
# <prefix>/lib/python3.X/dist-packages (Debian's python3 reads /usr/local/lib/python3.X/...).
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(_py_default lib/python3/dist-packages)
else()
  set(_py_default lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages)
endif()
set(COTRANS_PYTHON_INSTALL_DIR ${_py_default} CACHE STRING
  "Where the cotrans Python package is installed, relative to the prefix")
install(TARGETS _cotrans LIBRARY DESTINATION ${COTRANS_PYTHON_INSTALL_DIR}/cotrans)
foreach(f ${_py_package})
  install(FILES cotrans/${f} DESTINATION ${COTRANS_PYTHON_INSTALL_DIR}/cotrans)
endforeach()

if(COTRANS_BUILD_TESTS)
  # One ctest entry per test file, run by Debian's interpreter on the build tree's package.
  file(GLOB _py_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.py)
  foreach(t ${_py_tests})
    get_filename_component(_name ${t} NAME_WE)
    add_test(NAME python.${_name}
      COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${t}
      WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/tests)
    set_tests_properties(python.${_name} PROPERTIES
      ENVIRONMENT "PYTHONPATH=${COTRANS_PYTHON_BUILD_DIR};COTRANS_CLI=$<TARGET_FILE:cotrans>;COTRANS_SOURCE=${CMAKE_SOURCE_DIR}"
      TIMEOUT 600)
    if(_name MATCHES "_long$")
      set_tests_properties(python.${_name} PROPERTIES LABELS long)
    endif()
  endforeach()
endif()
