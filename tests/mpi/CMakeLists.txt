# MPI suite: one GoogleTest program with its own main (mpi_main.cpp), run under mpiexec at
# 1, 2 and 4 ranks. Every rank returns the same status; only rank 0 prints gtest's output.
file(GLOB mpi_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(talus_mpi_tests ${mpi_sources})
target_link_libraries(talus_mpi_tests PRIVATE talus_lib talus_warnings GTest::gtest)
target_compile_definitions(talus_mpi_tests PRIVATE
  TALUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  TALUS_BINARY="$<TARGET_FILE:talus>")
add_dependencies(talus_mpi_tests talus)

foreach(ranks 1 2 4)
  add_test(NAME mpi.ranks${ranks}
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${ranks} --oversubscribe
                   $<TARGET_FILE:talus_mpi_tests>)
  set_tests_properties(mpi.ranks${ranks} PROPERTIES
    TIMEOUT 1200
    LABELS mpi
    ENVIRONMENT "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
endforeach()
