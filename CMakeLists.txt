cmake_minimum_required(VERSION 3.25)
project(talus VERSION 0.1.0 DESCRIPTION "Contact dynamics for cohesive granular geomaterials"
        LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TALUS_WERROR "Treat warnings as errors" OFF)
option(TALUS_WITH_PETSC "Build the PETSc/Tao reference solver (needs PETSc via pkg-config)" ON)
option(TALUS_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(TALUS_BUILD_TESTS "Build the GoogleTest suites" ON)
option(TALUS_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)

# ---- dependencies ---------------------------------------------------------------------------
find_package(MPI REQUIRED COMPONENTS C CXX)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

set(HDF5_PREFER_PARALLEL TRUE)
find_package(HDF5 REQUIRED COMPONENTS C)
if(NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR
    "talus needs a parallel (MPI) build of HDF5, but only a serial one was found "
    "(${HDF5_C_INCLUDE_DIRS}). On Debian: apt-get install libhdf5-openmpi-dev "
    "(tools/setup.sh does it), then re-run cmake in a fresh build folder.")
endif()

find_package(tomlplusplus 3 REQUIRED)

find_package(PkgConfig REQUIRED)
set(TALUS_HAVE_PETSC OFF)
if(TALUS_WITH_PETSC)
  pkg_check_modules(PETSC IMPORTED_TARGET PETSc)
  if(PETSC_FOUND)
    set(TALUS_HAVE_PETSC ON)
  endif()
endif()
message(STATUS "talus: PETSc/Tao reference solver: ${TALUS_HAVE_PETSC}"
               " (PETSc ${PETSC_VERSION})")
message(STATUS "talus: parallel HDF5 ${HDF5_VERSION}, MPI ${MPI_CXX_VERSION}")

# ---- warnings, sanitizers -------------------------------------------------------------------
add_library(talus_warnings INTERFACE)
target_compile_options(talus_warnings INTERFACE -Wall -Wextra -Wpedantic)
if(TALUS_WERROR)
  target_compile_options(talus_warnings INTERFACE -Werror)
endif()
if(TALUS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- version --------------------------------------------------------------------------------
# The stamp (version, git hash, "-dirty" for a modified tree, build type, compiler, PETSc) is
# rewritten from the tree's git state at every build by src/core/build_info.cmake, not only at
# configure time, so that output files name the code that wrote them.
if(TALUS_HAVE_PETSC)
  set(TALUS_HAVE_PETSC_BOOL true)
else()
  set(TALUS_HAVE_PETSC_BOOL false)
endif()
set(talus_build_info_args
    -DSRC=${CMAKE_SOURCE_DIR} -DIN=${CMAKE_SOURCE_DIR}/src/core/build_info.cpp.in
    -DOUT=${CMAKE_BINARY_DIR}/generated/build_info.cpp -DPROJECT_VERSION=${PROJECT_VERSION}
    -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE} -DCMAKE_CXX_COMPILER_ID=${CMAKE_CXX_COMPILER_ID}
    -DCMAKE_CXX_COMPILER_VERSION=${CMAKE_CXX_COMPILER_VERSION}
    -DTALUS_HAVE_PETSC_BOOL=${TALUS_HAVE_PETSC_BOOL})
execute_process(COMMAND ${CMAKE_COMMAND} ${talus_build_info_args} -P
                        ${CMAKE_SOURCE_DIR}/src/core/build_info.cmake)
add_custom_target(talus_build_info
                  COMMAND ${CMAKE_COMMAND} ${talus_build_info_args} -P
                          ${CMAKE_SOURCE_DIR}/src/core/build_info.cmake
                  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/build_info.cpp
                  COMMENT "talus version stamp" VERBATIM)

# ---- library --------------------------------------------------------------------------------
file(GLOB_RECURSE talus_sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*.cpp)
list(FILTER talus_sources EXCLUDE REGEX "/src/app/")
if(NOT TALUS_HAVE_PETSC)
  list(FILTER talus_sources EXCLUDE REGEX "/petsc_")
endif()
add_library(talus_lib STATIC ${talus_sources} ${CMAKE_BINARY_DIR}/generated/build_info.cpp)
add_dependencies(talus_lib talus_build_info)
target_include_directories(talus_lib PUBLIC ${CMAKE_SOURCE_DIR}/include)
target_include_directories(talus_lib SYSTEM PUBLIC ${HDF5_C_INCLUDE_DIRS})
target_compile_definitions(talus_lib PUBLIC ${HDF5_C_DEFINITIONS} TOML_HEADER_ONLY=0
                           $<$<BOOL:${TALUS_HAVE_PETSC}>:TALUS_HAVE_PETSC=1>)
target_link_libraries(talus_lib PUBLIC MPI::MPI_CXX Eigen3::Eigen tomlplusplus::tomlplusplus
                      ${HDF5_C_LIBRARIES} PRIVATE talus_warnings)
if(TALUS_HAVE_PETSC)
  target_link_libraries(talus_lib PUBLIC PkgConfig::PETSC)
endif()

add_executable(talus src/app/main.cpp)
file(GLOB talus_app_sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/app/*.cpp)
target_sources(talus PRIVATE ${talus_app_sources})
target_link_libraries(talus PRIVATE talus_lib talus_warnings)

# ---- tests and benchmarks -------------------------------------------------------------------
if(TALUS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
