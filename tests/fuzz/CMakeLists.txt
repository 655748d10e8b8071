# The fuzz targets (docs/bad-inputs.md, "Fuzzing"): one harness per reader of user files,
# tests/fuzz/<target>.cc, declared by tests/fuzz/<target>.cmake with odil_fuzz_target().
#
# - With ODIL_FUZZ=ON (clang; scripts/fuzz.sh) each becomes a libFuzzer executable.
# - In the normal and the sanitizer builds each becomes <target>_replay, the same harness behind
#   a plain main() (replay_main.cc), and the ctest test fuzz.replay.<target> feeds it every file of
#   the committed corpus (tests/fuzz/corpus/<target>/) and of the findings
#   (tests/fuzz/findings/<target>/: every input a fuzzer or a review found, minimised). So the unit
#   tests rerun every finding, and under ASan + UBSan in scripts/test.sh's second build.
#
# A target compiles the real source files under test into itself together with the few other
# sources they call, and links only the modules below them: linking odil::demo or odil::tasks
# instead would also build coordination, kinematics, planning and the rest (the KDL / NLopt / OMPL /
# FCL ones among the slowest to compile) in the clang build that scripts/test.sh pays for. If a
# reader starts calling code from another module, add that module to its DEPS (the link fails
# first).

# odil_fuzz_target(NAME SOURCES harness.cc under_test.cc ... DEPS odil::config ...)
function(odil_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  if(ODIL_FUZZ)
    odil_fuzzer(${name} SOURCES ${ARG_SOURCES} DEPS ${ARG_DEPS})
    return()
  endif()
  if(NOT ODIL_BUILD_TESTS)
    return()
  endif()
  add_executable(${name}_replay ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cc ${ARG_SOURCES})
  target_link_libraries(${name}_replay PRIVATE ${ARG_DEPS})
  target_compile_definitions(${name}_replay PRIVATE ODIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  odil_apply_flags(${name}_replay)
  set(inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/findings/${name})  # A target may have no finding yet.
    list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/findings/${name})
  endif()
  add_test(NAME fuzz.replay.${name} COMMAND ${name}_replay ${inputs})
  # Checks a harness samples for speed while fuzzing run on every replayed input.
  set_tests_properties(fuzz.replay.${name} PROPERTIES LABELS "unit;fuzz" TIMEOUT 600
                                                      ENVIRONMENT "ODIL_FUZZ_ROUND_TRIP_ALL=1")
endfunction()

file(GLOB ODIL_FUZZ_TARGET_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cmake)
foreach(target_file ${ODIL_FUZZ_TARGET_FILES})
  include(${target_file})
endforeach()
