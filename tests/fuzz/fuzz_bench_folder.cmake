# The `odil bench tasks` folder reader (bench.json and the trials' result.json files,
# apps/odil/bench/bench_folder.cc): resume, the trial processes and tasks-merge read through it.
# It needs nlohmann_json and config::ConfigError only; the benchmark's config stays YAML text there
# (bench_tasks.cc parses it with odil::trial), which this target does not link.
odil_fuzz_target(fuzz_bench_folder
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/fuzz_bench_folder.cc
          ${PROJECT_SOURCE_DIR}/apps/odil/bench/bench_folder.cc
  DEPS odil::config nlohmann_json::nlohmann_json)
# The harness includes the reader's header from the app's folder, not from include/.
foreach(target fuzz_bench_folder fuzz_bench_folder_replay)
  if(TARGET ${target})
    target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/apps/odil/bench)
  endif()
endforeach()
