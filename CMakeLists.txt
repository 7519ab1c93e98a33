cmake_minimum_required(VERSION 3.25)
project(talus VERSION 0.1.0 DESCRIPTION "Contact dynamics for cohesive granular geomaterials"
        LANGUAGES C CXX)
include(GNUInstallDirs)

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
# The tests and benchmarks are on for talus's own build, off by default when another project
# includes talus with add_subdirectory.
option(TALUS_BUILD_TESTS "Build the GoogleTest suites" ${PROJECT_IS_TOP_LEVEL})
option(TALUS_BUILD_BENCHMARKS "Build the Google Benchmark programs" ${PROJECT_IS_TOP_LEVEL})
option(TALUS_INSTALL "Install rules and the talus CMake package" ${PROJECT_IS_TOP_LEVEL})
option(TALUS_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only; the fuzz preset)" OFF)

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
find_package(nlohmann_json 3 REQUIRED)  # the cross-section files (GeoJSON)
find_package(CLI11 2 CONFIG REQUIRED)   # the command line (header-only)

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
# libFuzzer (tests/fuzz, tools/fuzz.sh): every translation unit with the fuzzer's coverage,
# AddressSanitizer and UBSan; the fuzz programs alone link libFuzzer's main.
if(TALUS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "talus: TALUS_FUZZ needs clang (libFuzzer); use the fuzz preset")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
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
    -DSRC=${PROJECT_SOURCE_DIR} -DIN=${PROJECT_SOURCE_DIR}/src/core/build_info.cpp.in
    -DOUT=${PROJECT_BINARY_DIR}/generated/build_info.cpp -DPROJECT_VERSION=${PROJECT_VERSION}
    -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE} -DCMAKE_CXX_COMPILER_ID=${CMAKE_CXX_COMPILER_ID}
    -DCMAKE_CXX_COMPILER_VERSION=${CMAKE_CXX_COMPILER_VERSION}
    -DTALUS_HAVE_PETSC_BOOL=${TALUS_HAVE_PETSC_BOOL})
execute_process(COMMAND ${CMAKE_COMMAND} ${talus_build_info_args} -P
                        ${PROJECT_SOURCE_DIR}/src/core/build_info.cmake)
add_custom_target(talus_build_info
                  COMMAND ${CMAKE_COMMAND} ${talus_build_info_args} -P
                          ${PROJECT_SOURCE_DIR}/src/core/build_info.cmake
                  BYPRODUCTS ${PROJECT_BINARY_DIR}/generated/build_info.cpp
                  COMMENT "talus version stamp" VERBATIM)

# ---- modules --------------------------------------------------------------------------------
# The module order, lowest first (docs/architecture.md): a module includes and links only itself
# and modules before it. This list is the one place the order is written: talus_module()
# refuses a link against a later module, and tools/check_layers.py (the layers.* tests) checks
# every #include "talus/<module>/..." against it.
set(TALUS_MODULES core parallel h5 geometry geology bodies detection laws contacts solver domain
                  scenes analysis prep io protocols problem app)
# The modules that may call MPI directly (MPI_ names, <mpi.h>), also checked by
# tools/check_layers.py; the others go through parallel/ or a solver::Coupling.
set(TALUS_MPI_MODULES parallel domain io)

# What every module compiles and links with: the public headers, the external libraries and
# their definitions (the same flags for every translation unit).
add_library(talus_base INTERFACE)
target_include_directories(talus_base INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                                $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(talus_base SYSTEM INTERFACE ${HDF5_C_INCLUDE_DIRS})
target_compile_definitions(talus_base INTERFACE ${HDF5_C_DEFINITIONS} TOML_HEADER_ONLY=0
                           $<$<BOOL:${TALUS_HAVE_PETSC}>:TALUS_HAVE_PETSC=1>)
target_link_libraries(talus_base INTERFACE MPI::MPI_CXX Eigen3::Eigen tomlplusplus::tomlplusplus
                      ${HDF5_C_LIBRARIES})
if(TALUS_HAVE_PETSC)
  target_link_libraries(talus_base INTERFACE PkgConfig::PETSC)
endif()

# Fails unless every module in `uses` comes before `module` in TALUS_MODULES.
function(talus_check_uses module)
  list(FIND TALUS_MODULES ${module} own)
  if(own LESS 0)
    message(FATAL_ERROR "talus: module '${module}' is not in TALUS_MODULES")
  endif()
  foreach(dep IN LISTS ARGN)
    list(FIND TALUS_MODULES ${dep} pos)
    if(pos LESS 0 OR NOT pos LESS own)
      message(FATAL_ERROR "talus: module '${module}' may not use '${dep}' "
                          "(TALUS_MODULES: ${TALUS_MODULES})")
    endif()
  endforeach()
endfunction()

# talus_module(NAME [USES MODULE...] [SOURCES EXTRA...] [EXECUTABLE TARGET]): the library
# talus_NAME of src/NAME/*.cpp (an INTERFACE library for a header-only module; with EXECUTABLE,
# the program TARGET instead), linked on exactly the modules it includes directly, which must
# come before it (tools/check_layers.py checks that USES matches the includes).
function(talus_module name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "EXECUTABLE" "USES;SOURCES")
  talus_check_uses(${name} ${arg_USES})
  file(GLOB sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${name}/*.cpp)
  if(NOT TALUS_HAVE_PETSC)
    list(FILTER sources EXCLUDE REGEX "/petsc_")
  endif()
  list(TRANSFORM arg_USES PREPEND talus_ OUTPUT_VARIABLE deps)
  if(arg_EXECUTABLE)
    add_executable(${arg_EXECUTABLE} ${sources} ${arg_SOURCES})
    target_link_libraries(${arg_EXECUTABLE} PRIVATE ${deps} $<BUILD_INTERFACE:talus_warnings>)
  elseif(sources OR arg_SOURCES)
    add_library(talus_${name} STATIC ${sources} ${arg_SOURCES})
    target_link_libraries(talus_${name} PUBLIC talus_base ${deps}
                          PRIVATE $<BUILD_INTERFACE:talus_warnings>)
  else()
    add_library(talus_${name} INTERFACE)
    target_link_libraries(talus_${name} INTERFACE talus_base ${deps})
  endif()
  if(NOT arg_EXECUTABLE)
    # talus::<module> in the installed package and for add_subdirectory users.
    set_target_properties(talus_${name} PROPERTIES EXPORT_NAME ${name})
    add_library(talus::${name} ALIAS talus_${name})
  endif()
endfunction()

talus_module(core SOURCES ${PROJECT_BINARY_DIR}/generated/build_info.cpp)
add_dependencies(talus_core talus_build_info)
talus_module(parallel USES core)
talus_module(h5 USES core)
talus_module(geometry USES core)
talus_module(geology USES core)
target_link_libraries(talus_geology PRIVATE nlohmann_json::nlohmann_json)  # GeoJSON
# Boost 1.74 Geometry includes headers Boost itself deprecated (a #pragma message each).
target_compile_definitions(talus_geology PRIVATE BOOST_ALLOW_DEPRECATED_HEADERS)
talus_module(bodies USES core geometry)
talus_module(detection USES core geometry bodies)
talus_module(laws USES core)
talus_module(contacts USES core laws)
talus_module(solver USES core geometry bodies detection contacts laws)
talus_module(domain USES core parallel geometry solver)
talus_module(scenes USES core laws solver)
talus_module(analysis USES core)
talus_module(prep USES core h5)
talus_module(io USES core h5 bodies laws contacts solver scenes)
talus_module(protocols USES core geometry bodies laws solver scenes analysis prep io geology)
talus_module(problem USES core parallel h5 laws contacts solver domain)

# Every library module, for the tests and benchmarks; talus::talus, the package's umbrella
# target, for other projects.
add_library(talus_lib INTERFACE)
set_target_properties(talus_lib PROPERTIES EXPORT_NAME talus)
add_library(talus::talus ALIAS talus_lib)
foreach(module IN LISTS TALUS_MODULES)
  if(TARGET talus_${module})
    target_link_libraries(talus_lib INTERFACE talus_${module})
  endif()
endforeach()

# The app module: the talus executable (command line, run loop, talus solve).
talus_module(app EXECUTABLE talus USES core parallel h5 contacts solver domain scenes analysis io
             protocols problem)
target_link_libraries(talus PRIVATE CLI11::CLI11)
set_target_properties(talus PROPERTIES EXPORT_NAME talus_exe)
add_executable(talus::talus_exe ALIAS talus)

# The manual page and the bash completion, written by talus from its command-line definitions
# into the build folder; docs/talus.1 is the committed copy, which the test Cli.ManPageIsCurrent
# compares with `talus man`, and the one installed (the install rules below also write the
# completion).
add_custom_target(talus_docs
                  COMMAND sh -c "$<TARGET_FILE:talus> man > ${PROJECT_BINARY_DIR}/talus.1"
                  COMMAND sh -c "$<TARGET_FILE:talus> completion bash > ${PROJECT_BINARY_DIR}/talus.bash"
                  BYPRODUCTS ${PROJECT_BINARY_DIR}/talus.1 ${PROJECT_BINARY_DIR}/talus.bash
                  COMMENT "talus manual page and bash completion" VERBATIM)

# ---- installation and the CMake package -----------------------------------------------------
# `cmake --install <build> --prefix P` puts the program in P/bin, the module libraries in
# P/lib, the headers in P/include/talus, the CMake package (find_package(talus): talus::talus,
# every module as talus::<module>, the program as talus::talus_exe) in P/lib/cmake/talus, the
# Python tools and the example inputs in P/share/talus, the docs in P/share/doc/talus, the
# manual page and the bash completion (docs/talus.1, README.md "Installing").
if(TALUS_INSTALL)
  include(CMakePackageConfigHelpers)
  set(talus_installed_libs talus_base talus_lib)
  foreach(module IN LISTS TALUS_MODULES)
    if(TARGET talus_${module})
      list(APPEND talus_installed_libs talus_${module})
    endif()
  endforeach()
  install(TARGETS ${talus_installed_libs} talus EXPORT talusTargets
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(DIRECTORY include/talus DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  set(talus_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/talus)
  install(EXPORT talusTargets NAMESPACE talus:: DESTINATION ${talus_cmake_dir})
  configure_package_config_file(cmake/talusConfig.cmake.in
                                ${PROJECT_BINARY_DIR}/talusConfig.cmake
                                INSTALL_DESTINATION ${talus_cmake_dir})
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/talusConfigVersion.cmake
                                   COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/talusConfig.cmake
                ${PROJECT_BINARY_DIR}/talusConfigVersion.cmake
          DESTINATION ${talus_cmake_dir})
  file(GLOB talus_python_tools CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tools/*.py)
  install(PROGRAMS ${talus_python_tools} DESTINATION ${CMAKE_INSTALL_DATADIR}/talus/tools)
  install(DIRECTORY input DESTINATION ${CMAKE_INSTALL_DATADIR}/talus)
  file(GLOB talus_docs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/docs/*.md
       ${PROJECT_SOURCE_DIR}/docs/*.png ${PROJECT_SOURCE_DIR}/docs/*.gif)
  install(FILES README.md ${talus_docs} DESTINATION ${CMAKE_INSTALL_DOCDIR})
  install(FILES docs/talus.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
  # The completion is written by the installed program itself, from its command line.
  set(talus_completion_dir
      "\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/bash-completion/completions")
  install(CODE "
    file(MAKE_DIRECTORY \"\$ENV{DESTDIR}${talus_completion_dir}\")
    execute_process(COMMAND \"$<TARGET_FILE:talus>\" completion bash
                    OUTPUT_FILE \"\$ENV{DESTDIR}${talus_completion_dir}/talus\"
                    RESULT_VARIABLE talus_completion_status)
    if(NOT talus_completion_status EQUAL 0)
      message(FATAL_ERROR \"talus completion bash failed: \${talus_completion_status}\")
    endif()")
endif()

# ---- tests and benchmarks -------------------------------------------------------------------
# The MPI traffic counter (tools/mpi_traffic.c): a PMPI library to preload into a run, which
# writes each rank's MPI calls, bytes and seconds (tools/comm_model.py, docs/performance.md).
if(TALUS_BUILD_BENCHMARKS)
  add_library(talus_mpi_traffic MODULE tools/mpi_traffic.c)
  target_link_libraries(talus_mpi_traffic PRIVATE MPI::MPI_C talus_warnings)
  set_target_properties(talus_mpi_traffic PROPERTIES PREFIX "lib" C_STANDARD 11)
  # Preloaded into other programs: never instrumented (a sanitizer runtime must come first).
  target_compile_options(talus_mpi_traffic PRIVATE -fno-sanitize=all)
  target_link_options(talus_mpi_traffic PRIVATE -fno-sanitize=all)
endif()
if(TALUS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TALUS_FUZZ OR TALUS_BUILD_TESTS)
  add_subdirectory(tests/fuzz)
endif()
