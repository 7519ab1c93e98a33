# Benchmarks (never run as tests): Google Benchmark programs; tools/bench_*.sh drive them
# and write JSON and plots under docs/.
find_package(benchmark REQUIRED)
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${bench_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE talus_lib talus_warnings benchmark::benchmark)
endforeach()
