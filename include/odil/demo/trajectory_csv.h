#pragma once
// trajectory.csv, the demonstrated joint trajectory of both arms (docs/demo-format.md): a header
// row naming every column with its unit, then one sample per row. Written by SaveDemonstration,
// read by LoadDemonstration, and readable on its own (a user may edit or produce it elsewhere).

#include <string>
#include <vector>

#include "odil/coordination/task_plan.h"

namespace odil::demo {

/// The column names in file order: t_s, left_q1_rad .. left_q7_rad, right_q1_rad ..
/// right_q7_rad, then per arm (left, right) <arm>_gripper_opening_m, <arm>_gripper_force_n.
std::vector<std::string> TrajectoryCsvColumns();

/// Writes `trajectory` with every number in its shortest exact form (FormatDouble), so that
/// ReadTrajectoryCsv(WriteTrajectoryCsv(t)) == t bit for bit. Throws config::ConfigError naming
/// the file if it cannot be written.
void WriteTrajectoryCsv(const std::string& path, const coordination::JointTrajectory& trajectory);

/// Reads a trajectory and checks it against the robot (assets/robot/yumi.yaml): at least two
/// samples, times strictly increasing, every joint within its limits (1e-3 rad tolerance) and no
/// faster between samples than 110 % of its velocity limit. Accepts a UTF-8 byte-order mark,
/// Windows line ends, spaces around cells and blank lines. Throws config::ConfigError naming the
/// file, line, sample and column of the first problem.
coordination::JointTrajectory ReadTrajectoryCsv(const std::string& path);

/// The shortest %.Ng (N = 15..17) that parses back to exactly x, so files stay readable (0.1,
/// not 0.10000000000000001) and a round trip is bit-exact. Shared with the demo.yaml writer.
std::string FormatDouble(double x);

}  // namespace odil::demo
