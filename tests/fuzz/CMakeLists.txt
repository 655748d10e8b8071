# The libFuzzer targets (ODIL_FUZZ=ON, cmake/Fuzz.cmake; run them with scripts/fuzz.sh).
#
# Each target compiles the real source file under test into itself together with the few other
# sources that file calls, and links only the modules below them. Linking odil::demo or
# odil::tasks instead would also build coordination, kinematics, planning and the rest of tasks
# (about 14 more files, the KDL / NLopt / OMPL / FCL ones among the slowest to compile) that the
# loaders never call, in the clang build scripts/test.sh pays for. If a loader starts calling code
# from another module, add that module here (the link fails first).

# demonstration.cc: the loader and the writer (the harness saves whatever loads). task_plan.cc:
# TaskPlan / JointTrajectory validation and the paradigm and primitive names.
odil_fuzzer(fuzz_demo_loader
  SOURCES fuzz_demo_loader.cc
          ${PROJECT_SOURCE_DIR}/src/demo/demonstration.cc
          ${PROJECT_SOURCE_DIR}/src/coordination/task_plan.cc
  DEPS odil::camera odil::robot odil::config odil::geometry yaml-cpp)

# task_spec.cc: ParseTask; it also holds MakeWorld, hence odil::sim (scenes, objects, World).
odil_fuzzer(fuzz_task_parser
  SOURCES fuzz_task_parser.cc
          ${PROJECT_SOURCE_DIR}/src/tasks/task_spec.cc
          ${PROJECT_SOURCE_DIR}/src/coordination/task_plan.cc
  DEPS odil::sim odil::robot odil::config odil::geometry yaml-cpp)
