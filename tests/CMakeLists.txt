# Test suites. Each folder's *.cpp files form one GoogleTest program:
#   unit/        serial unit tests
#   validation/  physics against exact answers, stiff and extreme cases
#   scenes/      small end-to-end runs of the talus executable
#   mpi/         run under mpiexec at 1, 2 and 4 ranks (added by the parallel engine)
find_package(GTest REQUIRED)
include(GoogleTest)

set(TALUS_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)

foreach(suite unit validation scenes)
  file(GLOB suite_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${suite}/*.cpp)
  if(suite_sources)
    add_executable(talus_${suite}_tests ${suite_sources})
    target_link_libraries(talus_${suite}_tests PRIVATE talus_lib talus_warnings GTest::gtest
                          GTest::gtest_main)
    target_compile_definitions(talus_${suite}_tests PRIVATE
      TALUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      TALUS_BINARY="$<TARGET_FILE:talus>"
      TALUS_PYTHON="/usr/bin/python3")
    add_dependencies(talus_${suite}_tests talus)
    gtest_discover_tests(talus_${suite}_tests DISCOVERY_TIMEOUT 60
                         PROPERTIES LABELS ${suite} TIMEOUT 600)
  endif()
endforeach()

add_subdirectory(mpi)
add_subdirectory(tools)

# A real single-node SLURM of its own (munged, slurmctld, slurmd on private ports): a reduced
# biaxial study as an sbatch array whose tasks are stopped by their time limit, checkpoint,
# requeue and resume, checked against the local runner. Skipped (77, with the reason) where
# SLURM is not installed or cannot start.
add_test(NAME slurm.study_requeue
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm/slurm_study.sh $<TARGET_FILE:talus>)
set_tests_properties(slurm.study_requeue PROPERTIES LABELS slurm TIMEOUT 1500
                     SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

if(TALUS_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

# The installable package (tests/package/test_package.sh, README.md "Installing"): this build
# installed into a temporary prefix, its files, the installed talus --version, and a project
# outside talus built on find_package(talus) and run; and talus included by add_subdirectory.
add_test(NAME package.install_consumer
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package/test_package.sh install ${PROJECT_SOURCE_DIR}
                 ${PROJECT_BINARY_DIR} ${CMAKE_COMMAND} ${CMAKE_GENERATOR})
add_test(NAME package.add_subdirectory
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package/test_package.sh subdir ${PROJECT_SOURCE_DIR}
                 ${PROJECT_BINARY_DIR} ${CMAKE_COMMAND} ${CMAKE_GENERATOR})
set_tests_properties(package.install_consumer package.add_subdirectory PROPERTIES
                     LABELS package TIMEOUT 600)
