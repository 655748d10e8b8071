# tasks::ParseTask. task_spec.cc also holds MakeWorld, hence odil::sim (scenes, objects, World).
odil_fuzz_target(fuzz_task_parser
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/fuzz_task_parser.cc
          ${PROJECT_SOURCE_DIR}/src/tasks/task_spec.cc
          ${PROJECT_SOURCE_DIR}/src/coordination/task_plan.cc
  DEPS odil::sim odil::robot odil::config odil::geometry yaml-cpp)
