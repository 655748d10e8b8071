#include "odil/demo/trajectory_csv.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

#include "odil/config/yaml_node.h"
#include "odil/robot/description.h"

namespace odil::demo {
namespace {

using config::ConfigError;
using coordination::JointTrajectory;
using robot::Arm;
using robot::kArmDof;
using robot::kNumArms;

std::string Join(const std::vector<std::string>& items, const std::string& separator) {
  std::string text;
  for (size_t i = 0; i < items.size(); ++i) text += (i ? separator : "") + items[i];
  return text;
}

// Splits on every comma, keeping empty fields (so "a,b," has three), and trims spaces and a
// trailing '\r' (a file edited on Windows).
std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    cell = line.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const size_t first = cell.find_first_not_of(" \t\r");
    const size_t last = cell.find_last_not_of(" \t\r");
    cells.push_back(first == std::string::npos ? "" : cell.substr(first, last - first + 1));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return cells;
}

// The robot's limits (assets/robot/yumi.yaml), read once: the fuzzer calls the loader a
// million times.
const robot::RobotDescription& Robot() {
  static const robot::RobotDescription description = robot::DefaultRobotDescription();
  return description;
}

// A demonstration the robot could have performed: at least two samples, every joint within its
// limits, and no faster between two samples than its velocity limit allows. A joint at 50 rad
// (limit 0.76) used to load, and the replay was then silently slowed 5.8x; a jump of 25 rad/s
// too (issue 23). Tolerances: 1e-3 rad past a limit (a recorded encoder value may sit a hair
// beyond a soft limit) and 10 % over the velocity limit (finite differences of recorded
// states; the built-in demos reach at most 100 % of it, uncover_scissor).
void CheckAgainstRobotLimits(const JointTrajectory& trajectory, const std::string& path,
                             const std::vector<int>& sample_lines) {
  constexpr double kPositionToleranceRad = 1e-3;
  constexpr double kVelocityFactor = 1.1;
  if (trajectory.size() < 2) {
    throw ConfigError(path + ": " + std::to_string(trajectory.size()) +
                      " sample(s); a demonstration needs at least 2");
  }
  const robot::RobotDescription& robot = Robot();
  for (int a = 0; a < kNumArms; ++a) {
    const robot::ArmDescription& arm = robot.arms[a];
    for (std::size_t i = 0; i < trajectory.size(); ++i) {
      for (int j = 0; j < kArmDof; ++j) {
        const robot::JointDescription& joint = arm.joints[static_cast<std::size_t>(j)];
        const double q = trajectory.q_rad[a][i][j];
        const std::string where = path + ": line " + std::to_string(sample_lines[i]) + " (sample " +
                                  std::to_string(i) + ", t = " + FormatDouble(trajectory.t_s[i]) +
                                  " s), " + robot::ToString(static_cast<Arm>(a)) + " joint " +
                                  std::to_string(j + 1);
        if (q < joint.lower_rad - kPositionToleranceRad ||
            q > joint.upper_rad + kPositionToleranceRad) {
          throw ConfigError(where + " at " + FormatDouble(q) + " rad is outside its limits [" +
                            FormatDouble(joint.lower_rad) + ", " + FormatDouble(joint.upper_rad) +
                            "] rad");
        }
        if (i == 0) continue;
        const double speed = std::abs(q - trajectory.q_rad[a][i - 1][j]) /
                             (trajectory.t_s[i] - trajectory.t_s[i - 1]);
        if (speed > kVelocityFactor * joint.max_velocity_rad_s) {
          throw ConfigError(where + " moves at " + FormatDouble(speed) +
                            " rad/s from the sample before, faster than its limit " +
                            FormatDouble(joint.max_velocity_rad_s) + " rad/s");
        }
      }
    }
  }
}

}  // namespace

std::string FormatDouble(double x) {
  char buffer[40];
  for (int precision = 15; precision <= 17; ++precision) {
    std::snprintf(buffer, sizeof buffer, "%.*g", precision, x);
    if (std::strtod(buffer, nullptr) == x) break;
  }
  return buffer;
}

std::vector<std::string> TrajectoryCsvColumns() {
  std::vector<std::string> columns = {"t_s"};
  for (int a = 0; a < kNumArms; ++a) {
    const std::string arm = robot::ToString(static_cast<Arm>(a));
    for (int j = 1; j <= kArmDof; ++j) columns.push_back(arm + "_q" + std::to_string(j) + "_rad");
  }
  for (int a = 0; a < kNumArms; ++a) {
    const std::string arm = robot::ToString(static_cast<Arm>(a));
    columns.push_back(arm + "_gripper_opening_m");
    columns.push_back(arm + "_gripper_force_n");
  }
  return columns;
}

void WriteTrajectoryCsv(const std::string& path, const JointTrajectory& trajectory) {
  std::ofstream out(path);
  out << Join(TrajectoryCsvColumns(), ",") << "\n";
  for (size_t i = 0; i < trajectory.size(); ++i) {
    std::vector<std::string> row = {FormatDouble(trajectory.t_s[i])};
    for (int a = 0; a < kNumArms; ++a) {
      for (int j = 0; j < kArmDof; ++j) row.push_back(FormatDouble(trajectory.q_rad[a][i][j]));
    }
    for (int a = 0; a < kNumArms; ++a) {
      row.push_back(FormatDouble(trajectory.gripper_opening_m[a][i]));
      row.push_back(FormatDouble(trajectory.gripper_force_n[a][i]));
    }
    out << Join(row, ",") << "\n";
  }
  out.close();
  if (!out) throw ConfigError(path + ": could not write the file (permissions or disk space?)");
}

JointTrajectory ReadTrajectoryCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open file (missing or unreadable)");
  const std::vector<std::string> columns = TrajectoryCsvColumns();
  std::string line;
  if (!std::getline(in, line)) {
    throw ConfigError(path + ": file is empty (expected a header row: " + Join(columns, ",") + ")");
  }
  // A UTF-8 byte-order mark, as spreadsheet programs write it, is not part of the first name.
  if (line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
  const std::vector<std::string> header = SplitCsvLine(line);
  if (header.size() != columns.size()) {
    throw ConfigError(path + ": line 1 (header): expected " + std::to_string(columns.size()) +
                      " columns (" + Join(columns, ",") + "), got " +
                      std::to_string(header.size()));
  }
  for (size_t c = 0; c < columns.size(); ++c) {
    if (header[c] != columns[c]) {
      throw ConfigError(path + ": line 1 (header): column " + std::to_string(c + 1) + " is '" +
                        header[c] + "', expected '" + columns[c] + "'");
    }
  }

  JointTrajectory trajectory;
  std::vector<double> row(columns.size());
  std::vector<int> sample_lines;  // The file line of each sample, for the limit checks.
  int line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;  // Blank line.
    const std::string where = path + ": line " + std::to_string(line_number) + " (sample " +
                              std::to_string(trajectory.size()) + ")";
    const std::vector<std::string> cells = SplitCsvLine(line);
    if (cells.size() != columns.size()) {
      throw ConfigError(where + ": expected " + std::to_string(columns.size()) + " columns, got " +
                        std::to_string(cells.size()));
    }
    for (size_t c = 0; c < cells.size(); ++c) {
      char* end = nullptr;
      const double value = std::strtod(cells[c].c_str(), &end);
      if (cells[c].empty() || *end != '\0' || !std::isfinite(value)) {
        throw ConfigError(where + ", column " + std::to_string(c + 1) + " '" + columns[c] +
                          "': expected a finite number, got '" + cells[c] + "'");
      }
      row[c] = value;
    }
    if (!trajectory.t_s.empty() && !(row[0] > trajectory.t_s.back())) {
      throw ConfigError(where + ", column 1 't_s': time " + FormatDouble(row[0]) +
                        " s is not after the previous sample's " +
                        FormatDouble(trajectory.t_s.back()) + " s (times must strictly increase)");
    }
    trajectory.t_s.push_back(row[0]);
    sample_lines.push_back(line_number);
    size_t c = 1;
    for (int a = 0; a < kNumArms; ++a) {
      robot::ArmJoints q;
      for (int j = 0; j < kArmDof; ++j) q[j] = row[c++];
      trajectory.q_rad[a].push_back(q);
    }
    for (int a = 0; a < kNumArms; ++a) {
      trajectory.gripper_opening_m[a].push_back(row[c++]);
      trajectory.gripper_force_n[a].push_back(row[c++]);
    }
  }
  try {
    trajectory.Validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(path + ": " + e.what());
  }
  CheckAgainstRobotLimits(trajectory, path, sample_lines);
  return trajectory;
}

}  // namespace odil::demo
