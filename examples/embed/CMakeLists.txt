# An outside program that embeds cotrans: built against an installed package only.
#   cmake -S examples/embed -B build-embed -DCMAKE_PREFIX_PATH=<cotrans install prefix>
cmake_minimum_required(VERSION 3.25)
project(cotrans_embed LANGUAGES CXX)
find_package(cotrans 0.1 REQUIRED)

add_executable(embed main.cc)
target_link_libraries(embed PRIVATE cotrans::core cotrans::io)

# Every installed header compiles on its own (one translation unit each).
option(COTRANS_EMBED_CHECK_HEADERS "Compile each installed cotrans header alone" OFF)
if(COTRANS_EMBED_CHECK_HEADERS)
  get_target_property(include_dirs cotrans::core INTERFACE_INCLUDE_DIRECTORIES)
  list(GET include_dirs 0 include_dir)
  file(GLOB_RECURSE headers RELATIVE ${include_dir} ${include_dir}/cotrans/*.h)
  set(units "")
  foreach(h ${headers})
    string(MAKE_C_IDENTIFIER ${h} id)
    set(unit ${CMAKE_BINARY_DIR}/headers/${id}.cc)
    file(WRITE ${unit} "#include <${h}>\n")
    list(APPEND units ${unit})
  endforeach()
  add_library(header_check OBJECT ${units})
  target_link_libraries(header_check PRIVATE cotrans::core cotrans::io)
  target_compile_options(header_check PRIVATE -Wall -Wextra -Werror)
  add_dependencies(embed header_check)
endif()
