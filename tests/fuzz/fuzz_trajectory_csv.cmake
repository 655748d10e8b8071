# demo::ReadTrajectoryCsv / WriteTrajectoryCsv (trajectory_csv.cc); task_plan.cc for
# JointTrajectory::Validate. The robot's limits come from odil::robot (assets/robot/yumi.yaml).
odil_fuzz_target(fuzz_trajectory_csv
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/fuzz_trajectory_csv.cc
          ${PROJECT_SOURCE_DIR}/src/demo/trajectory_csv.cc
          ${PROJECT_SOURCE_DIR}/src/coordination/task_plan.cc
  DEPS odil::robot odil::config odil::geometry yaml-cpp)
