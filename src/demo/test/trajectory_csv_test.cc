// trajectory.csv read and written on its own (include/odil/demo/trajectory_csv.h); the file as
// part of a demo folder is tested in demonstration_test.cc.

#include "odil/demo/trajectory_csv.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "odil/config/yaml_node.h"

namespace odil::demo {
namespace {

namespace fs = std::filesystem;
using coordination::JointTrajectory;

class TrajectoryCsv : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) / ("odil_trajectory_csv_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

// Numbers with no short decimal form (1/3, pi, a subnormal-free tiny value) at every column.
JointTrajectory AwkwardTrajectory() {
  JointTrajectory t;
  for (int i = 0; i < 4; ++i) {
    t.t_s.push_back(i / 3.0);
    for (int a = 0; a < robot::kNumArms; ++a) {
      robot::ArmJoints q;
      for (int j = 0; j < robot::kArmDof; ++j) q[j] = 0.1 * std::sin(1.0 + i + 7 * a + j) / 3.0;
      t.q_rad[a].push_back(q);
      t.gripper_opening_m[a].push_back(0.025 + 1e-17 * i);
      t.gripper_force_n[a].push_back(M_PI * (a + 1));
    }
  }
  return t;
}

TEST_F(TrajectoryCsv, WriteThenReadIsBitExact) {
  const JointTrajectory t = AwkwardTrajectory();
  WriteTrajectoryCsv(Path("t.csv"), t);
  const JointTrajectory back = ReadTrajectoryCsv(Path("t.csv"));
  EXPECT_EQ(back.t_s, t.t_s);
  for (int a = 0; a < robot::kNumArms; ++a) {
    EXPECT_EQ(back.q_rad[a], t.q_rad[a]);
    EXPECT_EQ(back.gripper_opening_m[a], t.gripper_opening_m[a]);
    EXPECT_EQ(back.gripper_force_n[a], t.gripper_force_n[a]);
  }
}

TEST_F(TrajectoryCsv, HeaderHasEveryColumnWithItsUnit) {
  const std::vector<std::string> columns = TrajectoryCsvColumns();
  ASSERT_EQ(columns.size(), 1u + 2u * robot::kArmDof + 4u);
  EXPECT_EQ(columns.front(), "t_s");
  EXPECT_EQ(columns[1], "left_q1_rad");
  EXPECT_EQ(columns[robot::kArmDof + 1], "right_q1_rad");
  EXPECT_EQ(columns.back(), "right_gripper_force_n");
  WriteTrajectoryCsv(Path("t.csv"), AwkwardTrajectory());
  std::ifstream in(Path("t.csv"));
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header.substr(0, 24), "t_s,left_q1_rad,left_q2_");
}

TEST_F(TrajectoryCsv, ProblemsNameTheFileLineAndColumn) {
  WriteTrajectoryCsv(Path("t.csv"), AwkwardTrajectory());
  std::ifstream in(Path("t.csv"));
  std::stringstream buffer;
  buffer << in.rdbuf();
  std::string text = buffer.str();
  const std::size_t second_row = text.find('\n', text.find('\n') + 1) + 1;
  text.replace(text.find(',', second_row) + 1, 1, "x");  // Column 2 of line 3 (sample 1).
  std::ofstream(Path("bad.csv")) << text;
  try {
    ReadTrajectoryCsv(Path("bad.csv"));
    ADD_FAILURE() << "a non-numeric cell loaded";
  } catch (const config::ConfigError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(Path("bad.csv") + ": line 3 (sample 1), column 2 'left_q1_rad'"),
              std::string::npos)
        << message;
  }
  EXPECT_THROW(ReadTrajectoryCsv(Path("missing.csv")), config::ConfigError);
}

}  // namespace
}  // namespace odil::demo
