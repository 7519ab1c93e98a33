# A project that builds talus as a part of itself (add_subdirectory of talus's source tree;
# tests/package/test_package.sh): talus's own paths must be its project's, not this one's.
cmake_minimum_required(VERSION 3.25)
project(talus_subdir LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

set(TALUS_SOURCE "" CACHE PATH "talus's source tree")
add_subdirectory(${TALUS_SOURCE} talus EXCLUDE_FROM_ALL)
foreach(off TALUS_BUILD_TESTS TALUS_BUILD_BENCHMARKS TALUS_INSTALL)
  if(${off})
    message(FATAL_ERROR "${off} is on in a talus included by add_subdirectory")
  endif()
endforeach()

# Only the version, to keep the test short: talus::core alone is built.
add_executable(version main.cpp)
target_link_libraries(version PRIVATE talus::core)
