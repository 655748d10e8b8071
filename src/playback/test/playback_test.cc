#include "odil/playback/playback.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <unistd.h>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <sstream>

#include "odil/config/yaml_node.h"
#include "odil/playback/recording.h"

namespace odil::playback {
namespace {

namespace fs = std::filesystem;
using robot::Arm;
using robot::ArmJoints;

/// A robot whose joints move halfway to the target each period (enough to make a closed loop).
class FakeRobot : public robot::Robot {
 public:
  robot::JointState ReadJointState() override { return state_; }
  void CommandJointTargets(Arm arm, const ArmJoints& q) override { target_[robot::Index(arm)] = q; }
  void CommandGripper(Arm arm, double opening_m, double) override {
    state_.gripper_opening_m[robot::Index(arm)] = opening_m;
  }
  void WaitForNextPeriod() override {
    for (int a = 0; a < robot::kNumArms; ++a) {
      state_.velocity_rad_s[a] = (target_[a] - state_.position_rad[a]) * 0.5 / 0.1;
      state_.position_rad[a] += 0.5 * (target_[a] - state_.position_rad[a]);
    }
    state_.stamp_s += 0.1;
  }
  double control_period_s() const override { return 0.1; }
  void Stop() override { target_ = state_.position_rad; }

 private:
  robot::JointState state_;
  std::array<ArmJoints, 2> target_{ArmJoints::Zero(), ArmJoints::Zero()};
};

/// A camera whose images depend on the robot's joints, with noise-like float depth.
class FakeCamera : public robot::RgbdCamera {
 public:
  FakeCamera(std::string name, robot::CameraMount mount, FakeRobot* robot)
      : name_(std::move(name)), mount_(mount), robot_(robot) {
    intrinsics_ = camera::Intrinsics::FromFovY(32, 24, 1.0);
  }
  const std::string& name() const override { return name_; }
  robot::CameraMount mount() const override { return mount_; }
  Arm arm() const override { return Arm::kRight; }
  camera::Intrinsics intrinsics() const override { return intrinsics_; }
  geometry::Pose calibrated_extrinsics() const override {
    return geometry::Pose(
        Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())),
        Eigen::Vector3d(0.1, -0.2, 0.3));
  }
  robot::GrabStatus Grab(camera::RgbdFrame* frame) override {
    const robot::JointState s = robot_->ReadJointState();
    *frame = camera::MakeFrame(intrinsics_, s.stamp_s);
    cv::RNG rng(static_cast<std::uint64_t>(s.stamp_s * 1000) + 7);
    rng.fill(frame->rgb, cv::RNG::UNIFORM, 0, 256);
    rng.fill(frame->depth_m, cv::RNG::UNIFORM, 0.3, 1.2);
    frame->depth_m.at<float>(0, 0) = 0.0f;  // an invalid pixel
    frame->depth_m.at<float>(1, 1) += static_cast<float>(s.position_rad[1][0]) * 1e-7f;
    return {true, ""};
  }

 private:
  std::string name_;
  robot::CameraMount mount_;
  FakeRobot* robot_;
  camera::Intrinsics intrinsics_;
};

/// A deterministic "controller": the target depends on the joints and on the image, so a
/// different frame or joint state changes what it commands.
ArmJoints Decide(const robot::JointState& s, const camera::RgbdFrame* wrist) {
  ArmJoints q = s.q(Arm::kRight) + ArmJoints::Constant(0.05);
  if (wrist != nullptr) q[3] += 1e-3 * cv::mean(wrist->depth_m)[0] + 1e-6 * cv::mean(wrist->rgb)[1];
  return q;
}

/// Runs the controller for `periods` periods against the given interfaces; the global camera is
/// grabbed every third period. Returns the frames it saw.
std::vector<camera::RgbdFrame> Drive(robot::Robot& robot, robot::RgbdCamera& global,
                                     robot::RgbdCamera& wrist, int periods,
                                     const std::atomic<bool>* stop = nullptr) {
  std::vector<camera::RgbdFrame> seen;
  for (int k = 0; k < periods; ++k) {
    if (stop != nullptr && stop->load()) {
      robot.Stop();
      break;
    }
    const robot::JointState s = robot.ReadJointState();
    camera::RgbdFrame g, w;
    if (k % 3 == 0 && global.Grab(&g).ok) seen.push_back(g);
    const bool have_wrist = wrist.Grab(&w).ok;
    if (have_wrist) seen.push_back(w);
    robot.CommandJointTargets(Arm::kRight, Decide(s, have_wrist ? &w : nullptr));
    if (k == 2) robot.CommandGripper(Arm::kLeft, 0.02, 15.0);
    if (k + 1 < periods) robot.WaitForNextPeriod();
  }
  return seen;
}

class PlaybackTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("odil_playback_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  /// Records 10 periods of the fake controller into dir_/rec.
  std::vector<camera::RgbdFrame> Record() {
    FakeRobot robot;
    FakeCamera global("global", robot::CameraMount::kEyeToHand, &robot);
    FakeCamera wrist("wrist", robot::CameraMount::kEyeInHand, &robot);
    Recorder recorder(dir_ / "rec", robot.control_period_s());
    RecordingRobot rec_robot(robot, &recorder);
    RecordingCamera rec_global(global, &recorder), rec_wrist(wrist, &recorder);
    std::vector<camera::RgbdFrame> seen = Drive(rec_robot, rec_global, rec_wrist, kPeriods);
    recorder.Finish({{"task", "fake"}}, {{"converged", true}});
    return seen;
  }

  std::string ReadManifest() const {
    std::ifstream in(dir_ / "rec" / "recording.json");
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }
  void WriteManifest(const std::string& text) const {
    std::ofstream(dir_ / "rec" / "recording.json") << text;
  }
  /// The loader's error message for the recording as it now is ("" if it loads).
  std::string LoadError() const {
    try {
      LoadRecording(dir_ / "rec");
    } catch (const config::ConfigError& e) {
      return e.what();
    }
    return "";
  }

  static constexpr int kPeriods = 10;
  fs::path dir_;
};

TEST_F(PlaybackTest, PlaybackServesTheRecordedFramesAndJointStatesBitForBit) {
  const std::vector<camera::RgbdFrame> live = Record();
  const Recording recording = LoadRecording(dir_ / "rec");
  ASSERT_EQ(static_cast<int>(recording.periods.size()), kPeriods);
  ASSERT_EQ(recording.cameras.size(), 2u);
  EXPECT_EQ(recording.cameras[1].name, "wrist");
  EXPECT_EQ(recording.cameras[1].mount, robot::CameraMount::kEyeInHand);
  EXPECT_EQ(recording.source["task"], "fake");

  PlaybackRobot robot(recording);
  PlaybackCamera global(dir_ / "rec", recording, "global", robot);
  PlaybackCamera wrist(dir_ / "rec", recording, "wrist", robot);
  const geometry::Pose X_live =
      FakeCamera("x", robot::CameraMount::kEyeToHand, nullptr).calibrated_extrinsics();
  // Equal up to the last bit the Pose constructor's renormalisation may move.
  EXPECT_LE((global.calibrated_extrinsics().rotation().coeffs() - X_live.rotation().coeffs())
                .cwiseAbs()
                .maxCoeff(),
            4e-16);
  EXPECT_EQ(global.calibrated_extrinsics().translation(), X_live.translation());
  const std::vector<camera::RgbdFrame> replayed = Drive(robot, global, wrist, kPeriods);
  ASSERT_EQ(replayed.size(), live.size());
  for (std::size_t i = 0; i < live.size(); ++i) {
    EXPECT_EQ(cv::norm(live[i].rgb, replayed[i].rgb, cv::NORM_INF), 0.0) << "frame " << i;
    EXPECT_EQ(cv::norm(live[i].depth_m, replayed[i].depth_m, cv::NORM_INF), 0.0) << "frame " << i;
    EXPECT_EQ(live[i].stamp_s, replayed[i].stamp_s);
  }
  const PlaybackComparison c = ComparePlayback(recording, robot, 0.0);
  EXPECT_TRUE(c.reproduced()) << c.divergence << " at period " << c.first_divergent_period;
  EXPECT_EQ(c.joint_commands_compared, kPeriods);
  EXPECT_EQ(c.max_joint_deviation_rad, 0.0);
  EXPECT_EQ(global.missing(), 0);
  EXPECT_EQ(global.Unused(), 0);
}

TEST_F(PlaybackTest, ADifferentControllerIsCaughtAtTheFirstPeriodItDiffers) {
  Record();
  const Recording recording = LoadRecording(dir_ / "rec");
  PlaybackRobot robot(recording);
  PlaybackCamera global(dir_ / "rec", recording, "global", robot);
  PlaybackCamera wrist(dir_ / "rec", recording, "wrist", robot);
  for (int k = 0; k < kPeriods; ++k) {
    const robot::JointState s = robot.ReadJointState();
    camera::RgbdFrame w;
    const bool ok = wrist.Grab(&w).ok;
    ArmJoints q = Decide(s, ok ? &w : nullptr);
    if (k >= 4) q[6] += 1e-4;  // a "regression" from period 4 on
    robot.CommandJointTargets(Arm::kRight, q);
    if (k == 2) robot.CommandGripper(Arm::kLeft, 0.02, 15.0);
    if (k + 1 < kPeriods) robot.WaitForNextPeriod();
  }
  const PlaybackComparison c = ComparePlayback(recording, robot, 1e-9);
  EXPECT_FALSE(c.reproduced());
  EXPECT_EQ(c.first_divergent_period, 4);
  EXPECT_NEAR(c.max_joint_deviation_rad, 1e-4, 1e-12);
  EXPECT_NE(c.divergence.find("right arm joint target differs"), std::string::npos) << c.divergence;
  // It never asked for the global frames that were recorded.
  EXPECT_EQ(global.Unused(), 4);
}

TEST_F(PlaybackTest, AControllerRunningPastTheEndOrStoppingEarlyIsReported) {
  Record();
  const Recording recording = LoadRecording(dir_ / "rec");
  {
    PlaybackRobot robot(recording);
    PlaybackCamera global(dir_ / "rec", recording, "global", robot);
    PlaybackCamera wrist(dir_ / "rec", recording, "wrist", robot);
    Drive(robot, global, wrist, kPeriods + 5, robot.ended_flag());
    EXPECT_TRUE(robot.ended());
    const PlaybackComparison c = ComparePlayback(recording, robot, 0.0);
    EXPECT_EQ(c.first_divergent_period, kPeriods - 1);
    EXPECT_NE(c.divergence.find("still running"), std::string::npos) << c.divergence;
  }
  {
    PlaybackRobot robot(recording);
    PlaybackCamera global(dir_ / "rec", recording, "global", robot);
    PlaybackCamera wrist(dir_ / "rec", recording, "wrist", robot);
    Drive(robot, global, wrist, 6);
    const PlaybackComparison c = ComparePlayback(recording, robot, 0.0);
    EXPECT_EQ(c.periods_played, 6);
    EXPECT_NE(c.divergence.find("finished after 6 periods"), std::string::npos) << c.divergence;
  }
}

TEST_F(PlaybackTest, AGrabWhereNoFrameWasRecordedFailsLikeADroppedFrame) {
  Record();
  const Recording recording = LoadRecording(dir_ / "rec");
  PlaybackRobot robot(recording);
  PlaybackCamera global(dir_ / "rec", recording, "global", robot);
  robot.WaitForNextPeriod();  // period 1: the global camera was not grabbed live
  camera::RgbdFrame frame;
  const robot::GrabStatus status = global.Grab(&frame);
  EXPECT_FALSE(status.ok);
  EXPECT_NE(status.message.find("no global frame was recorded in period 1"), std::string::npos);
  EXPECT_EQ(global.missing(), 1);
  EXPECT_THROW(PlaybackCamera(dir_ / "rec", recording, "side", robot), config::ConfigError);
}

TEST_F(PlaybackTest, RecorderNeverWritesIntoAUsersFolder) {
  fs::create_directories(dir_ / "rec");
  std::ofstream(dir_ / "rec" / "notes.txt") << "mine";
  EXPECT_THROW(Recorder(dir_ / "rec", 0.1), config::ConfigError);
  std::ifstream in(dir_ / "rec" / "notes.txt");
  std::string text;
  in >> text;
  EXPECT_EQ(text, "mine");
}

TEST_F(PlaybackTest, AnUnfinishedRecordingIsRefusedAsSuch) {
  {
    FakeRobot robot;
    FakeCamera wrist("wrist", robot::CameraMount::kEyeInHand, &robot);
    Recorder recorder(dir_ / "rec", 0.1);
    RecordingRobot rec_robot(robot, &recorder);
    RecordingCamera rec_wrist(wrist, &recorder);
    camera::RgbdFrame frame;
    ASSERT_TRUE(rec_wrist.Grab(&frame).ok);
    // No Finish(): as if the process was killed.
  }
  EXPECT_NE(LoadError().find("interrupted or never finished"), std::string::npos) << LoadError();
}

TEST_F(PlaybackTest, CorruptManifestsGetErrorsNamingTheField) {
  Record();
  const std::string good = ReadManifest();
  struct Case {
    std::string from, to, expect;
  };
  const std::vector<Case> cases = {
      {"\"odil.recording\"", "\"odil.run\"", "format: expected 'odil.recording'"},
      {"\"version\": 1", "\"version\": 7", "version 7 is not supported"},
      {"\"control_period_s\": 0.1", "\"control_period_s\": -1", "control_period_s"},
      {"\"mount\": \"eye_in_hand\"", "\"mount\": \"on_the_wall\"", "cameras[1].mount"},
      {"\"width\": 32", "\"width\": \"32\"", "cameras[0].intrinsics.width: expected an integer"},
      {"\"camera\": 1", "\"camera\": 5", "periods[0].frames[1].camera"},
      {"\"rgb\": \"frames/wrist_00000_1.png\"", "\"rgb\": \"../../etc/passwd\"",
       "periods[0].frames[1].rgb: '../../etc/passwd' is not a file inside the folder"},
      {"\"rgb\": \"frames/wrist_00000_1.png\"", "\"rgb\": \"frames/gone.png\"", "does not exist"},
  };
  for (const Case& c : cases) {
    const std::size_t at = good.find(c.from);
    ASSERT_NE(at, std::string::npos) << c.from;
    std::string bad = good;
    bad.replace(at, c.from.size(), c.to);
    WriteManifest(bad);
    const std::string error = LoadError();
    EXPECT_NE(error.find(c.expect), std::string::npos) << "edit " << c.to << " gave: " << error;
    EXPECT_NE(error.find("recording.json"), std::string::npos) << error;
  }
  {
    nlohmann::json j = nlohmann::json::parse(good);
    j["periods"][3]["joint_commands"][0]["arm"] = "middle";
    WriteManifest(j.dump());
    EXPECT_NE(LoadError().find("periods[3].joint_commands[0].arm: expected left or right"),
              std::string::npos)
        << LoadError();
    j = nlohmann::json::parse(good);
    j["periods"][2]["joint_state"]["left"]["q_rad"][6] = "x";
    WriteManifest(j.dump());
    EXPECT_NE(LoadError().find("periods[2].joint_state.left.q_rad[6]: expected a finite number"),
              std::string::npos)
        << LoadError();
  }
  WriteManifest(good.substr(0, good.size() / 2));
  EXPECT_NE(LoadError().find("not valid JSON"), std::string::npos);
  WriteManifest(good);
  EXPECT_EQ(LoadError(), "");
  // A frame file replaced by one of another size is caught when it is read.
  const Recording recording = LoadRecording(dir_ / "rec");
  cv::Mat small(5, 5, CV_32FC1, cv::Scalar(1.0));
  cv::imwrite((dir_ / "rec" / recording.periods[0].frames[1].depth_file).string(), small);
  EXPECT_THROW(LoadFrame(dir_ / "rec", recording, recording.periods[0].frames[1]),
               config::ConfigError);
}

TEST_F(PlaybackTest, OutOfRangeValuesAndNamesAreRefusedNamingTheField) {
  Record();
  const nlohmann::json good = nlohmann::json::parse(ReadManifest());
  struct Case {
    std::function<void(nlohmann::json&)> edit;
    std::string expect;
  };
  const std::vector<Case> cases = {
      // Above 2^63 - 1 nlohmann stores an unsigned integer, which used to wrap to -1.
      {[](nlohmann::json& j) { j["periods"][0]["frames"][1]["camera"] = ~std::uint64_t{0}; },
       "periods[0].frames[1].camera: integer out of range"},
      {[](nlohmann::json& j) { j["cameras"][0]["intrinsics"]["width"] = ~std::uint64_t{0}; },
       "cameras[0].intrinsics.width: integer out of range"},
      {[](nlohmann::json& j) {
         j["cameras"][0]["intrinsics"] = {{"width", 100000}, {"height", 100000}, {"fx", 1e5},
                                          {"fy", 1e5},       {"cx", 5e4},        {"cy", 5e4}};
       },
       "cameras[0].intrinsics: 100000 x 100000 px is larger than a recording may have"},
      {[](nlohmann::json& j) { j["periods"][0]["joint_state"]["left"]["q_rad"].erase(6); },
       "periods[0].joint_state.left.q_rad: expected 7 numbers, got 6"},
      // A NUL would make every system call see "frames/x.png" while the manifest says more.
      {[](nlohmann::json& j) {
         j["periods"][0]["frames"][0]["rgb"] =
             j["periods"][0]["frames"][0]["rgb"].get<std::string>() + std::string(1, '\0') + "x";
       },
       "periods[0].frames[0].rgb: file name 'frames/global_00000_0.png\\x00x' contains a "
       "control character"},
      {[](nlohmann::json& j) { j["periods"][0]["frames"][0]["rgb"] = std::string(900, 'x'); },
       "cannot be inspected: File name too long"},
      {[](nlohmann::json& j) { j["periods"][0]["frames"][0]["depth"] = "frames"; },
       "periods[0].frames[0].depth: file '"},
      {[](nlohmann::json& j) { j["source"] = "fake"; }, "source: expected an object"},
      {[](nlohmann::json& j) {
         nlohmann::json deep = nlohmann::json::array();
         for (int i = 0; i < 100; ++i) deep = nlohmann::json::array({deep});
         j["outcome"]["deep"] = deep;
       },
       "(top level): lists and objects nested more than 64 deep"},
      {[](nlohmann::json& j) {
         for (std::size_t i = 0; i <= kMaxPerPeriod; ++i) {
           j["periods"][1]["frames"].push_back(j["periods"][1]["frames"][0]);
         }
       },
       "periods[1].frames: 66 entries, more than the 64 a recording may have"},
  };
  for (const Case& c : cases) {
    nlohmann::json bad = good;
    c.edit(bad);
    WriteManifest(bad.dump());
    const std::string error = LoadError();
    EXPECT_NE(error.find(c.expect), std::string::npos)
        << "expected: " << c.expect << "\ngot: " << error;
    EXPECT_NE(error.find("recording.json: "), std::string::npos) << error;
  }
}

TEST_F(PlaybackTest, DepthFilesAreCheckedBeforeAndAfterDecoding) {
  Record();
  const Recording recording = LoadRecording(dir_ / "rec");
  const FrameRef& ref = recording.periods[0].frames[1];
  const fs::path depth = dir_ / "rec" / ref.depth_file;
  auto error = [&] {
    try {
      LoadFrame(dir_ / "rec", recording, ref);
    } catch (const config::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  ASSERT_EQ(error(), "");
  cv::Mat depth_m = cv::imread(depth.string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth_m.type(), CV_32FC1);
  // A TIFF header declaring 100000 x 100000 px made OpenCV throw cv::Exception (above its 2^30
  // pixel limit), 30000 x 30000 px allocate 3.6 GB: both are now refused from the header.
  std::string tiff;
  {
    std::ifstream in(depth, std::ios::binary);
    std::stringstream bytes;
    bytes << in.rdbuf();
    tiff = bytes.str();
  }
  ASSERT_EQ(tiff.compare(0, 4, "II*\0", 4), 0);
  std::string huge = tiff;
  std::uint32_t ifd = 0;
  std::memcpy(&ifd, huge.data() + 4, 4);  // Little-endian, as is this machine.
  std::uint16_t entries = 0;
  std::memcpy(&entries, huge.data() + ifd, 2);
  for (std::uint16_t i = 0; i < entries; ++i) {
    char* e = huge.data() + ifd + 2 + 12 * i;
    std::uint16_t tag = 0;
    std::memcpy(&tag, e, 2);
    if (tag != 256 && tag != 257) continue;
    const std::uint16_t type = 4;  // LONG
    const std::uint32_t count = 1, value = 100000;
    std::memcpy(e + 2, &type, 2);
    std::memcpy(e + 4, &count, 4);
    std::memcpy(e + 8, &value, 4);
  }
  std::ofstream(depth, std::ios::binary | std::ios::trunc) << huge;
  EXPECT_NE(error().find("_depth.tiff: 100000 x 100000 px, the camera's images are 32 x 24"),
            std::string::npos)
      << error();
  // Another format OpenCV decodes to float (PFM) is not a recording's depth.
  fs::remove(depth);
  cv::imwrite((depth.string() + ".pfm"), depth_m);
  fs::rename(depth.string() + ".pfm", depth);
  EXPECT_NE(error().find("not a TIFF file"), std::string::npos) << error();
  // Values: an infinite depth would abort perception (camera::Lift), NaN or negative ones be
  // skipped as if invalid.
  for (const float bad :
       {std::numeric_limits<float>::infinity(), std::numeric_limits<float>::quiet_NaN(), -0.25f}) {
    cv::Mat edited = depth_m.clone();
    edited.at<float>(2, 3) = bad;
    ASSERT_TRUE(cv::imwrite(depth.string(), edited));
    EXPECT_NE(error().find("at pixel (u=3, v=2): expected finite metres >= 0 (0 = invalid)"),
              std::string::npos)
        << error();
  }
}

}  // namespace
}  // namespace odil::playback
