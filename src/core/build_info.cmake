# Writes the build's version stamp (src/core/build_info.cpp.in -> OUT) from the source tree's
# git state at build time, not at configure time: an incremental build after a commit, or of
# a modified tree, must not carry the hash of the commit the build directory was configured
# at. A tree whose tracked files differ from HEAD gets "-dirty". configure_file rewrites OUT
# only when its text changes, so an unchanged stamp recompiles nothing.
# Run by CMakeLists.txt at configure time and by the talus_build_info target at every build:
#   cmake -DSRC=... -DIN=... -DOUT=... -DPROJECT_VERSION=... -DCMAKE_BUILD_TYPE=...
#         -DCMAKE_CXX_COMPILER_ID=... -DCMAKE_CXX_COMPILER_VERSION=...
#         -DTALUS_HAVE_PETSC_BOOL=true|false -P src/core/build_info.cmake
execute_process(COMMAND git rev-parse --short=12 HEAD
                WORKING_DIRECTORY "${SRC}"
                OUTPUT_VARIABLE TALUS_GIT_HASH OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET RESULT_VARIABLE git_result)
if(NOT git_result EQUAL 0 OR TALUS_GIT_HASH STREQUAL "")
  set(TALUS_GIT_HASH "unknown")
else()
  execute_process(COMMAND git diff --quiet HEAD --
                  WORKING_DIRECTORY "${SRC}" ERROR_QUIET RESULT_VARIABLE dirty)
  if(NOT dirty EQUAL 0)
    set(TALUS_GIT_HASH "${TALUS_GIT_HASH}-dirty")
  endif()
endif()
configure_file("${IN}" "${OUT}" @ONLY)
