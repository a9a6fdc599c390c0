# Writes version.h with the source tree's current git commit (script mode, run at every
# build by the cotrans_version target, so that an incremental build does not keep the
# commit of the configure step). configure_file rewrites OUT only when its text changes, so
# an unchanged commit recompiles nothing. "+dirty" marks tracked files changed since it.
#   cmake -DSRC=<source dir> -DIN=<version.h.in> -DOUT=<version.h> -DPROJECT_VERSION=<x.y.z>
#         -P version.cmake
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY "${SRC}"
  OUTPUT_VARIABLE COTRANS_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT COTRANS_GIT_COMMIT)
  set(COTRANS_GIT_COMMIT "unknown")
else()
  execute_process(COMMAND git update-index -q --refresh WORKING_DIRECTORY "${SRC}"
    OUTPUT_QUIET ERROR_QUIET)  # a file touched but unchanged is not a change
  execute_process(COMMAND git diff-index --quiet HEAD -- WORKING_DIRECTORY "${SRC}"
    RESULT_VARIABLE dirty ERROR_QUIET)
  if(dirty)
    string(APPEND COTRANS_GIT_COMMIT "+dirty")
  endif()
endif()
configure_file("${IN}" "${OUT}" @ONLY)
