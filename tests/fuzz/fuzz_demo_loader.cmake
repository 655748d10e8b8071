# demo::LoadDemonstration. demonstration.cc: the loader and the writer (the harness saves whatever
# loads); trajectory_csv.cc: its trajectory.csv; task_plan.cc: TaskPlan / JointTrajectory
# validation and the paradigm and primitive names.
odil_fuzz_target(fuzz_demo_loader
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/fuzz_demo_loader.cc
          ${PROJECT_SOURCE_DIR}/src/demo/demonstration.cc
          ${PROJECT_SOURCE_DIR}/src/demo/trajectory_csv.cc
          ${PROJECT_SOURCE_DIR}/src/coordination/task_plan.cc
  DEPS odil::camera odil::robot odil::config odil::geometry yaml-cpp)
