# libFuzzer builds of the demo loader and the task-file parser (docs/bad-inputs.md; run them with
# scripts/fuzz.sh). With ODIL_FUZZ=ON every target defined after this file is included is
# compiled with coverage instrumentation for libFuzzer plus AddressSanitizer and
# UndefinedBehaviorSanitizer (as ODIL_SANITIZE does for the unit tests), and tests/fuzz adds the
# fuzz targets, linked with libFuzzer's main. Clang only: GCC has no libFuzzer.

if(NOT ODIL_FUZZ)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang" OR NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR
      "ODIL_FUZZ=ON needs Clang (libFuzzer), but the compilers are ${CMAKE_C_COMPILER_ID} / "
      "${CMAKE_CXX_COMPILER_ID}. Configure a fresh build folder with "
      "CC=clang-14 CXX=clang++-14 (scripts/fuzz.sh does).")
endif()

# fuzzer-no-link: coverage feedback in the project's code without a second main(). UBSan aborts
# on the first finding (-fno-sanitize-recover) so that libFuzzer records it as a crash.
set(ODIL_FUZZ_SANITIZERS -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                         -fno-sanitize-recover=undefined)
add_compile_options(${ODIL_FUZZ_SANITIZERS})
add_link_options(-fsanitize=address,undefined)

# odil_fuzzer(NAME SOURCES a.cc b.cc DEPS odil::config ...): one libFuzzer executable.
function(odil_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name} PRIVATE ODIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  odil_apply_flags(${name})
endfunction()
