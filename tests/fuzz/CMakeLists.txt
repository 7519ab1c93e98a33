# Fuzzing of the input readers (docs/development.md, "Fuzzing"). One target per reader:
#   scene          the scene reader (TOML) with every protocol's section
#   disk_file      a [[disk_file]]'s text file, through a fixed scene
#   cross_section  the cross-section reader (GeoJSON), and the layers' outline
#   number_table   the number-table reader (the landslide's accelerogram)
# Each target's rule: the reader returns or throws talus::InputError; anything else (another
# exception, a crash, a sanitizer report, a hang) is a finding.
#
# With TALUS_FUZZ (clang only, the `fuzz` preset): libFuzzer programs talus_fuzz_<target>,
# built by the target `talus_fuzz` and run by tools/fuzz.sh, with their seed corpora copied to
# <build>/tests/fuzz/seeds/<target>/. Otherwise (the gcc suite): the same targets linked with
# replay_main.cpp, and the tests fuzz.replay_<target>, which run every seed and every input of
# a past finding (regressions/<target>/) once.
set(talus_fuzz_targets scene disk_file cross_section number_table)
set(talus_fuzz_root ${PROJECT_SOURCE_DIR})
file(GLOB talus_fuzz_seeds_scene CONFIGURE_DEPENDS ${talus_fuzz_root}/input/*.toml
     ${talus_fuzz_root}/input/*/*.toml ${talus_fuzz_root}/tests/data/*.toml)
file(GLOB talus_fuzz_seeds_disk_file CONFIGURE_DEPENDS ${talus_fuzz_root}/input/*/data/*.txt
     ${talus_fuzz_root}/tests/data/*.txt)
file(GLOB_RECURSE talus_fuzz_seeds_cross_section CONFIGURE_DEPENDS
     ${talus_fuzz_root}/input/*.geojson)
file(GLOB_RECURSE talus_fuzz_seeds_number_table CONFIGURE_DEPENDS ${talus_fuzz_root}/input/*.csv)

if(TALUS_FUZZ)
  add_custom_target(talus_fuzz)
  foreach(target IN LISTS talus_fuzz_targets)
    add_executable(talus_fuzz_${target} fuzz_${target}.cpp)
    target_link_libraries(talus_fuzz_${target} PRIVATE talus_lib)
    target_link_options(talus_fuzz_${target} PRIVATE -fsanitize=fuzzer)
    add_dependencies(talus_fuzz talus_fuzz_${target})
    file(REMOVE_RECURSE ${CMAKE_CURRENT_BINARY_DIR}/seeds/${target})
    file(COPY ${talus_fuzz_seeds_${target}} DESTINATION ${CMAKE_CURRENT_BINARY_DIR}/seeds/${target})
  endforeach()
elseif(TALUS_BUILD_TESTS)
  foreach(target IN LISTS talus_fuzz_targets)
    add_executable(talus_fuzz_replay_${target} fuzz_${target}.cpp replay_main.cpp)
    target_link_libraries(talus_fuzz_replay_${target} PRIVATE talus_lib talus_warnings)
    set(regressions)
    if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${target})
      set(regressions ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${target})
    endif()
    add_test(NAME fuzz.replay_${target}
             COMMAND talus_fuzz_replay_${target} ${talus_fuzz_seeds_${target}} ${regressions})
    set_tests_properties(fuzz.replay_${target} PROPERTIES LABELS fuzz TIMEOUT 300)
  endforeach()
endif()
