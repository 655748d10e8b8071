#include "odil/demo/demonstration.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cfloat>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>

#include "odil/camera/image_io.h"
#include "odil/config/yaml_node.h"
#include "odil/robot/description.h"

namespace odil::demo {
namespace {

namespace fs = std::filesystem;
using config::ConfigError;
using coordination::KeyPose;
using coordination::KeyPoseFrame;
using coordination::Primitive;
using coordination::PrimitiveKind;
using geometry::Pose;
using robot::Arm;

constexpr unsigned kSeed = 20240611;
// Pose components are written exactly (shortest round-trip decimal); the measured difference is
// 0 for this seed. Pose normalises the quaternion it is built from, and re-normalising a unit
// quaternion may move a component by a few ulp of 1 (2.2e-16), so 1e-15 allows that and nothing
// more: a number printed with one digit too few would miss it by orders of magnitude.
constexpr double kPoseTolerance = 1e-15;
// Depth quantisation: the writer rounds z * units_per_m to the nearest integer (error <= half a
// unit) and the reader converts back in float; both float roundings are below 2 ulp of the
// largest depth, FLT_EPSILON * z_max each.
double DepthTolerance(double units_per_m, double max_depth_m) {
  return 0.5 / units_per_m + 2.0 * FLT_EPSILON * max_depth_m;
}
constexpr double kGlobalMaxDepthM = 2.0;
constexpr double kWristMaxDepthM = 0.5;

std::string ReadText(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

void WriteText(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

// Replaces the one occurrence of `from` in the file (fails the test if it is not there once).
void ReplaceInFile(const fs::path& path, const std::string& from, const std::string& to) {
  std::string text = ReadText(path);
  const size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos) << "'" << from << "' not in " << path;
  ASSERT_EQ(text.find(from, at + 1), std::string::npos) << "'" << from << "' twice in " << path;
  text.replace(at, from.size(), to);
  WriteText(path, text);
}

Pose RandomPose(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  geometry::Vector6d x;
  for (int i = 0; i < 6; ++i) x[i] = u(rng);
  return geometry::FromTranslationAxisAngle(x);
}

BottleneckView RandomView(const std::string& name, const camera::Intrinsics& K, double min_depth_m,
                          double max_depth_m, std::mt19937& rng) {
  BottleneckView view;
  view.camera = name;
  view.frame = camera::MakeFrame(K, 0.25);
  cv::RNG cv_rng(rng());
  cv_rng.fill(view.frame.rgb, cv::RNG::UNIFORM, 0, 256);
  cv_rng.fill(view.frame.depth_m, cv::RNG::UNIFORM, min_depth_m, max_depth_m);
  // Some invalid pixels (0), which must stay exactly 0.
  for (int i = 0; i < 50; ++i) {
    view.frame.depth_m.at<float>(static_cast<int>(rng() % K.height),
                                 static_cast<int>(rng() % K.width)) = 0.0f;
  }
  view.mask = cv::Mat::zeros(K.height, K.width, CV_8UC1);
  view.mask(cv::Rect(K.width / 4, K.height / 3, K.width / 2, K.height / 3)).setTo(255);
  view.X_extrinsics = RandomPose(rng);
  return view;
}

Demonstration MakeDemo(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> angle(-2.5, 2.5);
  Demonstration demo;
  demo.task = "lift_rack";
  demo.created_by = "demonstration_test: seed " + std::to_string(seed);
  demo.servo_arm = Arm::kRight;
  for (int a = 0; a < robot::kNumArms; ++a) {
    for (int j = 0; j < robot::kArmDof; ++j) {
      demo.bottleneck_state.position_rad[a][j] = angle(rng);
      demo.bottleneck_state.velocity_rad_s[a][j] = 0.01 * angle(rng);
    }
    demo.bottleneck_state.gripper_opening_m[a] = 0.01 * (a + 1) + 1e-4 * angle(rng);
  }
  demo.bottleneck_state.stamp_s = 12.345;
  demo.X_RB = RandomPose(rng);
  demo.global =
      RandomView("global", camera::Intrinsics::FromFovY(64, 48, 0.7), 0.3, kGlobalMaxDepthM, rng);
  demo.wrist =
      RandomView("wrist", camera::Intrinsics::FromFovY(48, 32, 1.0), 0.07, kWristMaxDepthM, rng);

  // A random walk the robot could perform (the loader checks the limits): within the joint
  // limits, at most 0.05 rad per 0.1 s sample (0.5 rad/s; the slowest limit is 3.1 rad/s).
  constexpr int kSamples = 60;
  constexpr double kDtS = 0.1;
  const robot::RobotDescription robot = robot::DefaultRobotDescription();
  std::uniform_real_distribution<double> unit(0.0, 1.0), step(-0.05, 0.05);
  auto& traj = demo.trajectory;
  std::array<robot::ArmJoints, robot::kNumArms> walk;
  for (int a = 0; a < robot::kNumArms; ++a) {
    for (int j = 0; j < robot::kArmDof; ++j) {
      const robot::JointDescription& joint = robot.arms[a].joints[static_cast<std::size_t>(j)];
      walk[a][j] = joint.lower_rad + unit(rng) * (joint.upper_rad - joint.lower_rad);
    }
  }
  for (int i = 0; i < kSamples; ++i) {
    traj.t_s.push_back(i * kDtS);
    for (int a = 0; a < robot::kNumArms; ++a) {
      robot::ArmJoints& q = walk[a];
      for (int j = 0; j < robot::kArmDof; ++j) {
        const robot::JointDescription& joint = robot.arms[a].joints[static_cast<std::size_t>(j)];
        q[j] = std::clamp(q[j] + step(rng), joint.lower_rad, joint.upper_rad);
      }
      traj.q_rad[a].push_back(q);
      traj.gripper_opening_m[a].push_back(0.04 + 0.01 * angle(rng));
      traj.gripper_force_n[a].push_back(20.0 + angle(rng));
    }
  }

  // Stabilize-Act: the left arm reaches and holds the object, the right (servo) arm acts.
  demo.plan.paradigm = coordination::Paradigm::kStabilizeAct;
  demo.plan.servo_arm = Arm::kRight;
  Primitive stabilize;
  stabilize.kind = PrimitiveKind::kStabilize;
  stabilize.t_begin_s = 0.0;
  stabilize.t_end_s = 2.0;
  for (int k = 0; k < 2; ++k) {
    KeyPose key;
    key.X_RE = RandomPose(rng);
    key.frame = k == 0 ? KeyPoseFrame::kObject : KeyPoseFrame::kRobot;
    key.linear = k == 1;
    key.gripper_opening_m = 0.01 * (k + 1);
    key.gripper_force_n = 15.0 + k;
    key.dwell_s = 0.3 * k;
    stabilize.key_poses.push_back(key);
  }
  demo.plan.primitives[robot::Index(Arm::kLeft)].push_back(stabilize);
  Primitive act;
  act.kind = PrimitiveKind::kAct;
  act.t_begin_s = 1.5;
  act.t_end_s = (kSamples - 1) * kDtS;
  demo.plan.primitives[robot::Index(Arm::kRight)].push_back(act);
  return demo;
}

void ExpectPoseEq(const Pose& expected, const Pose& actual, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_LE((expected.translation() - actual.translation()).cwiseAbs().maxCoeff(), kPoseTolerance);
  EXPECT_LE((expected.rotation().coeffs() - actual.rotation().coeffs()).cwiseAbs().maxCoeff(),
            kPoseTolerance);
}

// Largest |a - b| over pixels, and whether zeros (invalid depth) stayed zeros exactly.
double MaxDepthError(const cv::Mat& a, const cv::Mat& b, bool* zeros_kept) {
  double max_error = 0.0;
  *zeros_kept = true;
  for (int v = 0; v < a.rows; ++v) {
    for (int u = 0; u < a.cols; ++u) {
      const float za = a.at<float>(v, u), zb = b.at<float>(v, u);
      max_error = std::max(max_error, std::abs(static_cast<double>(za) - zb));
      if ((za == 0.0f) != (zb == 0.0f)) *zeros_kept = false;
    }
  }
  return max_error;
}

double ImageDifference(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_INF); }

class DemonstrationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("odil_demo_test_" + std::to_string(getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }

  // Saves the seeded demo to root_/name and returns the folder.
  fs::path SaveGood(const std::string& name = "demo") {
    const fs::path dir = root_ / name;
    SaveDemonstration(MakeDemo(kSeed), dir, false);
    return dir;
  }

  // Loading `dir` must throw a ConfigError whose message contains every one of `needles`.
  static void ExpectLoadError(const fs::path& dir, const std::vector<std::string>& needles) {
    try {
      (void)LoadDemonstration(dir);
      ADD_FAILURE() << "loading " << dir << " did not throw";
    } catch (const ConfigError& e) {
      const std::string message = e.what();
      for (const std::string& needle : needles) {
        EXPECT_NE(message.find(needle), std::string::npos)
            << "message lacks '" << needle << "': " << message;
      }
    }
  }

  static size_t EntriesIn(const fs::path& dir) {
    return static_cast<size_t>(
        std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
  }

  fs::path root_;
};

TEST_F(DemonstrationTest, RoundTripKeepsEveryField) {
  SCOPED_TRACE("seed " + std::to_string(kSeed));
  const Demonstration saved = MakeDemo(kSeed);
  const fs::path dir = root_ / "demo";
  SaveDemonstration(saved, dir, false);
  const Demonstration loaded = LoadDemonstration(dir);

  EXPECT_EQ(loaded.format_version, kFormatVersion);
  EXPECT_EQ(loaded.task, saved.task);
  EXPECT_EQ(loaded.created_by, saved.created_by);
  EXPECT_EQ(loaded.servo_arm, saved.servo_arm);
  ExpectPoseEq(saved.X_RB, loaded.X_RB, "X_RB");
  EXPECT_TRUE(saved.loaded_from.empty());
  EXPECT_EQ(loaded.loaded_from, dir);  // Not saved: where it was read from.

  const robot::JointState& s0 = saved.bottleneck_state;
  const robot::JointState& s1 = loaded.bottleneck_state;
  EXPECT_EQ(s1.stamp_s, s0.stamp_s);
  for (int a = 0; a < robot::kNumArms; ++a) {
    EXPECT_EQ(s1.position_rad[a], s0.position_rad[a]);
    EXPECT_EQ(s1.velocity_rad_s[a], s0.velocity_rad_s[a]);
    EXPECT_EQ(s1.gripper_opening_m[a], s0.gripper_opening_m[a]);
  }

  // The units the folder declares: 1 mm for the global D415, 0.1 mm for the wrist D405.
  const config::YamlNode yaml = config::YamlNode::LoadFile((dir / "demo.yaml").string());
  const std::array<double, 2> expected_units = {1000.0, 10000.0};
  const std::array<double, 2> max_depth_m = {kGlobalMaxDepthM, kWristMaxDepthM};
  for (int c = 0; c < 2; ++c) {
    const std::string slot = c == 0 ? "global" : "wrist";
    SCOPED_TRACE(slot);
    const BottleneckView& v0 = c == 0 ? saved.global : saved.wrist;
    const BottleneckView& v1 = c == 0 ? loaded.global : loaded.wrist;
    EXPECT_EQ(v1.camera, v0.camera);
    const camera::Intrinsics& K0 = v0.frame.intrinsics;
    const camera::Intrinsics& K1 = v1.frame.intrinsics;
    EXPECT_EQ(K1.width, K0.width);
    EXPECT_EQ(K1.height, K0.height);
    EXPECT_EQ(K1.fx, K0.fx);
    EXPECT_EQ(K1.fy, K0.fy);
    EXPECT_EQ(K1.cx, K0.cx);
    EXPECT_EQ(K1.cy, K0.cy);
    EXPECT_EQ(v1.frame.stamp_s, v0.frame.stamp_s);
    ExpectPoseEq(v0.X_extrinsics, v1.X_extrinsics, slot + " extrinsics");
    std::string why;
    EXPECT_TRUE(camera::ValidateFrame(v1.frame, &why)) << why;
    EXPECT_EQ(ImageDifference(v0.frame.rgb, v1.frame.rgb), 0.0);
    EXPECT_EQ(ImageDifference(v0.mask, v1.mask), 0.0);

    const double units_per_m = yaml["cameras"][slot]["depth_units_per_m"].AsDouble();
    EXPECT_EQ(units_per_m, expected_units[c]);
    bool zeros_kept = false;
    const double error_m = MaxDepthError(v0.frame.depth_m, v1.frame.depth_m, &zeros_kept);
    EXPECT_TRUE(zeros_kept);
    EXPECT_LE(error_m, DepthTolerance(units_per_m, max_depth_m[c]));
    // Thousands of uniform depths hit rounding errors near half a unit: the error shows the
    // quantisation really is the declared unit and not something finer or coarser.
    EXPECT_GE(error_m, 0.4 / units_per_m);
  }

  const auto& t0 = saved.trajectory;
  const auto& t1 = loaded.trajectory;
  EXPECT_EQ(t1.t_s, t0.t_s);
  for (int a = 0; a < robot::kNumArms; ++a) {
    EXPECT_EQ(t1.q_rad[a], t0.q_rad[a]);
    EXPECT_EQ(t1.gripper_opening_m[a], t0.gripper_opening_m[a]);
    EXPECT_EQ(t1.gripper_force_n[a], t0.gripper_force_n[a]);
  }

  EXPECT_EQ(loaded.plan.paradigm, saved.plan.paradigm);
  EXPECT_EQ(loaded.plan.servo_arm, saved.plan.servo_arm);
  for (int a = 0; a < robot::kNumArms; ++a) {
    ASSERT_EQ(loaded.plan.primitives[a].size(), saved.plan.primitives[a].size());
    for (size_t i = 0; i < saved.plan.primitives[a].size(); ++i) {
      const Primitive& p0 = saved.plan.primitives[a][i];
      const Primitive& p1 = loaded.plan.primitives[a][i];
      EXPECT_EQ(p1.kind, p0.kind);
      EXPECT_EQ(p1.t_begin_s, p0.t_begin_s);
      EXPECT_EQ(p1.t_end_s, p0.t_end_s);
      EXPECT_EQ(p1.object, p0.object);
      ASSERT_EQ(p1.key_poses.size(), p0.key_poses.size());
      for (size_t k = 0; k < p0.key_poses.size(); ++k) {
        const KeyPose& k0 = p0.key_poses[k];
        const KeyPose& k1 = p1.key_poses[k];
        ExpectPoseEq(k0.X_RE, k1.X_RE, "key pose " + std::to_string(k));
        EXPECT_EQ(k1.frame, k0.frame);
        EXPECT_EQ(k1.linear, k0.linear);
        EXPECT_EQ(k1.gripper_opening_m, k0.gripper_opening_m);
        EXPECT_EQ(k1.gripper_force_n, k0.gripper_force_n);
        EXPECT_EQ(k1.dwell_s, k0.dwell_s);
      }
    }
  }
}

TEST_F(DemonstrationTest, FilesAreReadableByOtherTools) {
  const fs::path dir = SaveGood();
  for (const char* file :
       {"demo.yaml", "trajectory.csv", "global_rgb.png", "global_depth.png", "global_mask.png",
        "wrist_rgb.png", "wrist_depth.png", "wrist_mask.png"}) {
    EXPECT_TRUE(fs::is_regular_file(dir / file)) << file;
  }
  // Plain 16-bit PNG holding depth in the declared unit, readable without odil.
  const cv::Mat raw = cv::imread((dir / "wrist_depth.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(raw.type(), CV_16UC1);
  const Demonstration demo = MakeDemo(kSeed);
  const float z_m = demo.wrist.frame.depth_m.at<float>(5, 7);
  EXPECT_NEAR(raw.at<std::uint16_t>(5, 7), z_m * 1e4, 0.5 + 1e4 * FLT_EPSILON * kWristMaxDepthM);
  // The CSV header names every column.
  std::ifstream csv(dir / "trajectory.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("t_s,left_q1_rad,", 0), 0u) << header;
  EXPECT_NE(header.find(",right_gripper_force_n"), std::string::npos) << header;
}

TEST_F(DemonstrationTest, FarWristDepthFallsBackToMillimetres) {
  Demonstration demo = MakeDemo(kSeed);
  constexpr double kFarM = 20.0;  // Beyond 16 bits at 0.1 mm (6.5535 m).
  demo.wrist.frame.depth_m.at<float>(3, 4) = static_cast<float>(kFarM);
  const fs::path dir = root_ / "far";
  SaveDemonstration(demo, dir, false);
  const config::YamlNode yaml = config::YamlNode::LoadFile((dir / "demo.yaml").string());
  const double units_per_m = yaml["cameras"]["wrist"]["depth_units_per_m"].AsDouble();
  EXPECT_EQ(units_per_m, 1000.0);
  const Demonstration loaded = LoadDemonstration(dir);
  bool zeros_kept = false;
  EXPECT_LE(MaxDepthError(demo.wrist.frame.depth_m, loaded.wrist.frame.depth_m, &zeros_kept),
            DepthTolerance(units_per_m, kFarM));
  EXPECT_TRUE(zeros_kept);
}

TEST_F(DemonstrationTest, RefusesToOverwriteWithoutForceAndLeavesFolderUntouched) {
  const fs::path dir = root_ / "demo";
  fs::create_directories(dir);
  WriteText(dir / "notes.txt", "my notes");
  try {
    SaveDemonstration(MakeDemo(kSeed), dir, false);
    ADD_FAILURE() << "overwrote a non-empty folder without force";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("--force"), std::string::npos) << e.what();
  }
  EXPECT_EQ(EntriesIn(dir), 1u);
  EXPECT_EQ(ReadText(dir / "notes.txt"), "my notes");
  EXPECT_EQ(EntriesIn(root_), 1u);  // No staging folder left beside it.

  SaveDemonstration(MakeDemo(kSeed), dir, true);
  EXPECT_FALSE(fs::exists(dir / "notes.txt"));
  EXPECT_NO_THROW((void)LoadDemonstration(dir));
}

TEST_F(DemonstrationTest, FailedSaveLeavesNoPartialFolder) {
  Demonstration demo = MakeDemo(kSeed);
  // The global images are written before the wrist depth fails, so the failure is mid-save.
  demo.wrist.frame.depth_m.at<float>(2, 2) = std::numeric_limits<float>::quiet_NaN();
  const fs::path dir = root_ / "demo";
  try {
    SaveDemonstration(demo, dir, false);
    ADD_FAILURE() << "saved a NaN depth";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("wrist_depth.png"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir));
  EXPECT_EQ(EntriesIn(root_), 0u);

  // With force over an existing demo, a failed save keeps the old one.
  const fs::path good = SaveGood("good");
  EXPECT_THROW(SaveDemonstration(demo, good, true), ConfigError);
  EXPECT_NO_THROW((void)LoadDemonstration(good));
  EXPECT_EQ(EntriesIn(root_), 1u);
}

TEST_F(DemonstrationTest, RefusesToSaveAnInvalidDemo) {
  Demonstration demo = MakeDemo(kSeed);
  demo.global.mask.setTo(0);
  EXPECT_THROW(SaveDemonstration(demo, root_ / "a", false), ConfigError);
  demo = MakeDemo(kSeed);
  demo.plan.paradigm = coordination::Paradigm::kActAct;  // Has a stabilize primitive.
  EXPECT_THROW(SaveDemonstration(demo, root_ / "b", false), ConfigError);
  EXPECT_EQ(EntriesIn(root_), 0u);
}

TEST_F(DemonstrationTest, MissingFolder) {
  ExpectLoadError(root_ / "nope", {"nope", "does not exist"});
}

// Issue 23: a file, FIFO or loop of links given as --demo was reported as "does not exist"; an
// empty demo.yaml as "missing required field" naming no field; a trajectory.csv saved with a
// UTF-8 byte-order mark as "column 1 is 't_s', expected 't_s'".
TEST_F(DemonstrationTest, WhatIsAtTheDemoPathIsNamed) {
  WriteText(root_ / "a_file", "x");
  ExpectLoadError(root_ / "a_file", {"a_file", "is a file, not a demo folder"});
  ASSERT_EQ(::mkfifo((root_ / "a_fifo").c_str(), 0600), 0);
  ExpectLoadError(root_ / "a_fifo", {"a_fifo", "is a device, FIFO or socket, not a demo folder"});
  fs::create_symlink(root_ / "loop_b", root_ / "loop_a");
  fs::create_symlink(root_ / "loop_a", root_ / "loop_b");
  ExpectLoadError(root_ / "loop_a", {"loop_a", "cannot be inspected"});
  const fs::path dir = SaveGood();
  WriteText(dir / "demo.yaml", "");
  ExpectLoadError(dir, {"demo.yaml", "the file is empty", "format_version"});
  fs::remove(dir / "demo.yaml");
  fs::create_directory(dir / "demo.yaml");
  ExpectLoadError(dir, {"demo.yaml", "is a folder"});
}

TEST_F(DemonstrationTest, TrajectoryWithAByteOrderMarkLoads) {
  const fs::path dir = SaveGood();
  const Demonstration before = LoadDemonstration(dir);
  WriteText(dir / "trajectory.csv", "\xEF\xBB\xBF" + ReadText(dir / "trajectory.csv"));
  const Demonstration after = LoadDemonstration(dir);
  EXPECT_EQ(after.trajectory.t_s, before.trajectory.t_s);
  EXPECT_EQ(after.trajectory.q_rad[0], before.trajectory.q_rad[0]);
}

TEST_F(DemonstrationTest, MissingYaml) {
  const fs::path dir = SaveGood();
  fs::remove(dir / "demo.yaml");
  ExpectLoadError(dir, {"demo.yaml", "missing"});
}

TEST_F(DemonstrationTest, MissingImageFile) {
  const fs::path dir = SaveGood();
  fs::remove(dir / "wrist_depth.png");
  ExpectLoadError(dir, {"demo.yaml", "cameras.wrist.depth", "wrist_depth.png", "does not exist"});
}

TEST_F(DemonstrationTest, MissingTrajectoryFile) {
  const fs::path dir = SaveGood();
  fs::remove(dir / "trajectory.csv");
  ExpectLoadError(dir, {"demo.yaml", "trajectory", "trajectory.csv", "does not exist"});
}

TEST_F(DemonstrationTest, UnknownFormatVersion) {
  const fs::path dir = SaveGood();
  ReplaceInFile(dir / "demo.yaml", "format_version: 1\n", "format_version: 2\nnew_field: 3\n");
  ExpectLoadError(dir, {"demo.yaml", "format_version", "unknown format version 2"});
}

TEST_F(DemonstrationTest, MissingFormatVersion) {
  const fs::path dir = SaveGood();
  ReplaceInFile(dir / "demo.yaml", "format_version: 1\n", "");
  ExpectLoadError(dir, {"demo.yaml", "format_version", "missing"});
}

TEST_F(DemonstrationTest, MissingField) {
  const fs::path dir = SaveGood();
  ReplaceInFile(dir / "demo.yaml", "task: lift_rack\n", "");
  ExpectLoadError(dir, {"demo.yaml", "task", "missing"});
}

TEST_F(DemonstrationTest, UnknownKey) {
  const fs::path dir = SaveGood();
  ReplaceInFile(dir / "demo.yaml", "task: lift_rack\n", "task: lift_rack\ntsak: typo\n");
  ExpectLoadError(dir, {"demo.yaml", "unknown key 'tsak'"});
}

TEST_F(DemonstrationTest, NonUnitQuaternion) {
  const fs::path dir = SaveGood();
  // Scale the quaternion of X_RB by 2 (the first quat_xyzw in the file).
  const config::YamlNode yaml = config::YamlNode::LoadFile((dir / "demo.yaml").string());
  std::string text = ReadText(dir / "demo.yaml");
  const size_t at = text.find("quat_xyzw: [");
  ASSERT_NE(at, std::string::npos);
  const size_t end = text.find(']', at);
  const std::vector<double> q = yaml["X_RB"]["quat_xyzw"].AsDoubles();
  text.replace(at, end - at + 1,
               "quat_xyzw: [" + std::to_string(2 * q[0]) + ", " + std::to_string(2 * q[1]) + ", " +
                   std::to_string(2 * q[2]) + ", " + std::to_string(2 * q[3]) + "]");
  WriteText(dir / "demo.yaml", text);
  ExpectLoadError(dir, {"demo.yaml", "X_RB.quat_xyzw", "norm"});
}

TEST_F(DemonstrationTest, MatrixDisagreesWithQuaternion) {
  const fs::path dir = SaveGood();
  const config::YamlNode yaml = config::YamlNode::LoadFile((dir / "demo.yaml").string());
  std::string text = ReadText(dir / "demo.yaml");
  // Shift the matrix translation x of X_RB (first matrix row's last entry) by 1 cm.
  const size_t matrix_at = text.find("matrix:");
  ASSERT_NE(matrix_at, std::string::npos);
  const size_t row_end = text.find(']', matrix_at);
  const size_t last_comma = text.rfind(',', row_end);
  const double x_m = yaml["X_RB"]["xyz"].AsDoubles()[0];
  text.replace(last_comma, row_end - last_comma, ", " + std::to_string(x_m + 0.01));
  WriteText(dir / "demo.yaml", text);
  ExpectLoadError(dir, {"demo.yaml", "X_RB.matrix", "disagrees"});
}

TEST_F(DemonstrationTest, RgbOfWrongSize) {
  const fs::path dir = SaveGood();
  camera::WriteRgbPng((dir / "global_rgb.png").string(), cv::Mat(24, 32, CV_8UC3, cv::Scalar(9)));
  ExpectLoadError(
      dir, {"global_rgb.png", "cameras.global.rgb", "32x24", "cameras.global.intrinsics", "64x48"});
}

TEST_F(DemonstrationTest, DepthOfWrongSize) {
  const fs::path dir = SaveGood();
  camera::WriteDepthPng((dir / "wrist_depth.png").string(),
                        cv::Mat(32, 47, CV_32FC1, cv::Scalar(0.2)), 1e4);
  ExpectLoadError(dir, {"wrist_depth.png", "47x32", "cameras.wrist.intrinsics", "48x32"});
}

// Issue 23: an object without depth at the bottleneck failed every trial, blamed on the global
// registration; it is refused at load, naming the depth image and the mask.
TEST_F(DemonstrationTest, DepthWithNoValidPixelOnTheObjectIsRefused) {
  const fs::path dir = SaveGood();
  camera::WriteDepthPng((dir / "wrist_depth.png").string(),
                        cv::Mat(32, 48, CV_32FC1, cv::Scalar(0.0)), 1e4);
  ExpectLoadError(dir, {"cameras.wrist.depth", "no pixel of the object", "wrist_mask.png",
                        "wrist_depth.png", "all 0"});
}

TEST_F(DemonstrationTest, AnImageThatIsAFolderIsNamedAsOne) {
  const fs::path dir = SaveGood();
  fs::remove(dir / "trajectory.csv");
  fs::create_directories(dir / "trajectory.csv");
  ExpectLoadError(dir, {"demo.yaml", "trajectory", "trajectory.csv", "is a folder, not a file"});
}

TEST_F(DemonstrationTest, MaskOfWrongSize) {
  const fs::path dir = SaveGood();
  camera::WriteMaskPng((dir / "wrist_mask.png").string(), cv::Mat(33, 48, CV_8UC1, cv::Scalar(1)));
  ExpectLoadError(dir,
                  {"wrist_mask.png", "cameras.wrist.mask", "48x33", "cameras.wrist.intrinsics"});
}

TEST_F(DemonstrationTest, EmptyMask) {
  const fs::path dir = SaveGood();
  camera::WriteMaskPng((dir / "global_mask.png").string(), cv::Mat::zeros(48, 64, CV_8UC1));
  ExpectLoadError(dir, {"global_mask.png", "empty"});
}

TEST_F(DemonstrationTest, DepthWithWrongPixelType) {
  const fs::path dir = SaveGood();
  // An 8-bit grey image where the 16-bit depth belongs (e.g. a mask saved under the wrong name).
  ASSERT_TRUE(
      cv::imwrite((dir / "global_depth.png").string(), cv::Mat(48, 64, CV_8UC1, cv::Scalar(7))));
  ExpectLoadError(dir, {"cameras.global.depth", "global_depth.png", "16-bit"});
}

TEST_F(DemonstrationTest, TrajectoryRowWithMissingColumn) {
  const fs::path dir = SaveGood();
  std::string text = ReadText(dir / "trajectory.csv");
  // Drop the last cell of the third sample (line 4).
  size_t line_start = 0;
  for (int i = 0; i < 3; ++i) line_start = text.find('\n', line_start) + 1;
  const size_t line_end = text.find('\n', line_start);
  const size_t last_comma = text.rfind(',', line_end);
  text.erase(last_comma, line_end - last_comma);
  WriteText(dir / "trajectory.csv", text);
  ExpectLoadError(dir, {"trajectory.csv", "line 4", "sample 2", "expected 19 columns, got 18"});
}

// Issue 23: trajectory.csv with a joint at 50 rad (limit 0.76) loaded and the replay was then
// silently slowed 5.8x; jumps of 25 rad/s loaded too; a single sample is no demonstration.
TEST_F(DemonstrationTest, TrajectoryTheRobotCouldNotPerformIsRefused) {
  const fs::path dir = SaveGood();
  const std::string good = ReadText(dir / "trajectory.csv");
  // Column 3 is the left arm's joint 2 (limits [-2.50, 0.76] rad). Sample 5 is line 7.
  auto with_cell = [&](int line, int column, const std::string& value) {
    std::stringstream in(good), out;
    std::string row;
    for (int l = 1; std::getline(in, row); ++l) {
      if (l == line) {
        std::vector<std::string> cells;
        std::stringstream cs(row);
        for (std::string c; std::getline(cs, c, ',');) cells.push_back(c);
        cells[static_cast<std::size_t>(column - 1)] = value;
        row.clear();
        for (std::size_t c = 0; c < cells.size(); ++c) row += (c ? "," : "") + cells[c];
      }
      out << row << "\n";
    }
    return out.str();
  };
  WriteText(dir / "trajectory.csv", with_cell(7, 3, "50"));
  ExpectLoadError(dir, {"trajectory.csv", "line 7 (sample 5, t = ", "left joint 2", "50 rad",
                        "outside its limits"});
  // 25 rad/s between two samples 0.1 s apart: 2.5 rad more than the sample before, within the
  // limits of joint 5 ([-5.06, 5.06] rad, limit 6.98 rad/s).
  std::stringstream rows(good);
  std::string line;
  for (int l = 1; l <= 7; ++l) std::getline(rows, line);
  std::stringstream cells(line);
  std::string cell;
  for (int c = 1; c <= 6; ++c) std::getline(cells, cell, ',');
  const double q5 = std::stod(cell);
  const double jumped = q5 > 0.0 ? q5 - 2.5 : q5 + 2.5;
  WriteText(dir / "trajectory.csv", with_cell(7, 6, std::to_string(jumped)));
  ExpectLoadError(dir, {"trajectory.csv", "sample 5", "left joint 5",
                        "rad/s from the sample before", "faster than its limit"});
  // One sample.
  std::stringstream head(good);
  std::string header, first;
  std::getline(head, header);
  std::getline(head, first);
  WriteText(dir / "trajectory.csv", header + "\n" + first + "\n");
  ExpectLoadError(dir, {"trajectory.csv", "1 sample(s); a demonstration needs at least 2"});
}

TEST_F(DemonstrationTest, TrajectoryNonNumericCell) {
  const fs::path dir = SaveGood();
  std::string text = ReadText(dir / "trajectory.csv");
  // Line 3 (sample 1), column 4 (left_q3_rad).
  size_t start = text.find('\n', text.find('\n') + 1) + 1;
  for (int c = 0; c < 3; ++c) start = text.find(',', start) + 1;
  text.replace(start, text.find(',', start) - start, "abc");
  WriteText(dir / "trajectory.csv", text);
  ExpectLoadError(dir, {"trajectory.csv", "line 3", "sample 1", "column 4 'left_q3_rad'", "abc"});
}

TEST_F(DemonstrationTest, TrajectoryTimeNotIncreasing) {
  const fs::path dir = SaveGood();
  // Sample 2's time (0.2 s) becomes 0.1 s, the previous sample's.
  ReplaceInFile(dir / "trajectory.csv", "\n0.2,", "\n0.1,");
  ExpectLoadError(dir, {"trajectory.csv", "line 4", "sample 2", "t_s", "strictly increase"});
}

TEST_F(DemonstrationTest, TrajectoryWrongHeader) {
  const fs::path dir = SaveGood();
  ReplaceInFile(dir / "trajectory.csv", "left_q2_rad,", "left_q2,");
  ExpectLoadError(dir, {"trajectory.csv", "line 1", "column 3", "left_q2_rad"});
}

TEST_F(DemonstrationTest, TrajectoryInvariantViolated) {
  const fs::path dir = SaveGood();
  ReplaceInFile(dir / "trajectory.csv", "\n0,", "\n0.05,");  // Must start at t = 0.
  ExpectLoadError(dir, {"trajectory.csv", "t = 0"});
}

TEST_F(DemonstrationTest, InvalidTaskPlan) {
  const fs::path dir = SaveGood();
  // The left arm's stabilize is not allowed under act-act.
  ReplaceInFile(dir / "demo.yaml", "paradigm: stabilize-act", "paradigm: act-act");
  ExpectLoadError(dir, {"demo.yaml", "plan", "invalid task plan", "not allowed"});
}

TEST_F(DemonstrationTest, UnknownParadigm) {
  const fs::path dir = SaveGood();
  ReplaceInFile(dir / "demo.yaml", "paradigm: stabilize-act", "paradigm: stabilise-act");
  ExpectLoadError(dir, {"demo.yaml", "plan.paradigm", "stabilise-act"});
}

TEST_F(DemonstrationTest, PlanServoArmDisagrees) {
  const fs::path dir = SaveGood();
  // The plan's servo_arm is indented under plan; the demo's is at top level.
  ReplaceInFile(dir / "demo.yaml", "  servo_arm: right", "  servo_arm: left");
  ExpectLoadError(dir, {"demo.yaml", "plan.servo_arm", "differs"});
}

// Found by fuzz_demo_loader (docs/bad-inputs.md): depth_units_per_m: 1e-300 loaded, turning every
// depth into inf and the invalid zeros into NaN (a demo that then could not be saved again).
TEST_F(DemonstrationTest, DepthUnitsOutOfRange) {
  int i = 0;
  for (const std::string units : {"0", "-1000", "1e-300", "0.5", "1e300", "1e7"}) {
    SCOPED_TRACE(units);
    const fs::path dir = SaveGood("units" + std::to_string(i++));
    ReplaceInFile(dir / "demo.yaml", "depth_units_per_m: 1000\n",
                  "depth_units_per_m: " + units + "\n");
    ExpectLoadError(dir, {"demo.yaml", "cameras.global.depth_units_per_m", "within [1, 1000000]"});
  }
  // The ends of the range load.
  for (const std::string units : {"1", "1000000"}) {
    const fs::path dir = SaveGood("units" + std::to_string(i++));
    ReplaceInFile(dir / "demo.yaml", "depth_units_per_m: 1000\n",
                  "depth_units_per_m: " + units + "\n");
    EXPECT_NO_THROW((void)LoadDemonstration(dir)) << units;
  }
}

TEST_F(DemonstrationTest, FileNameOutsideFolder) {
  const fs::path dir = SaveGood();
  ReplaceInFile(dir / "demo.yaml", "rgb: global_rgb.png", "rgb: ../global_rgb.png");
  ExpectLoadError(dir, {"demo.yaml", "cameras.global.rgb", "plain file name"});
}

}  // namespace
}  // namespace odil::demo
