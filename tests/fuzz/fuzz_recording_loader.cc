// libFuzzer target for the recording loader that `odil playback` uses:
// odil::playback::LoadRecording and LoadFrame (src/playback/recording.cc), then the playback
// robot and cameras that serve what was loaded (src/playback/playback.cc). The folder format is
// in docs/playback.md; findings and what a user gets for each bad input are in
// docs/bad-inputs.md. Run it with `bash scripts/fuzz.sh fuzz_recording_loader`.
//
// Input layout. A recording is a folder (recording.json and frames/*.png, *_depth.tiff), so the
// input is cut into files at every line that starts with "#@file ":
//
//   <recording.json text>
//   #@file frames/wrist_00000_1_depth.tiff
//   <that file's bytes>
//   ...
//
// The text before the first marker is recording.json. A section whose NAME is one of the default
// frame files below replaces that file's bytes (up to the next marker or the end of the input);
// a section with any other name is ignored, so that no input can write outside the folder or
// leave a file behind for the next input. The default frame files are what the real Recorder
// writes for a short recording of two 8 x 6 px cameras ("global" eye-to-hand, "wrist"
// eye-in-hand) over three periods, made once at start-up; the seed corpus holds that recording's
// manifest (tests/fuzz/corpus/fuzz_recording_loader/), so an unmodified seed loads completely.
//
// The property checked: LoadRecording and LoadFrame either succeed or throw
// odil::config::ConfigError; any other exception, a crash, a sanitizer report, a leak, a hang or
// more than the fuzzer's memory limit is a finding (an abort with a message). On a recording that
// loads, every frame it references is read with LoadFrame, and the recording is then played
// back: PlaybackRobot and one PlaybackCamera per camera, the recorded commands issued again,
// period by period. Issuing exactly the recorded commands must reproduce the recording
// (ComparePlayback), and the joint states served must be the recorded ones.
//
// Files live in a temporary folder (mkdtemp under $TMPDIR) removed at exit. ODIL_FUZZ_VERBOSE=1
// prints each input's outcome, e.g. `ODIL_FUZZ_VERBOSE=1
// build-fuzz/tests/fuzz/fuzz_recording_loader tests/fuzz/corpus/fuzz_recording_loader/*`.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <typeinfo>
#include <vector>

#include "fuzz_support.h"
#include "odil/camera/rgbd_frame.h"
#include "odil/config/yaml_node.h"
#include "odil/playback/playback.h"
#include "odil/playback/recording.h"

namespace {

namespace fs = std::filesystem;
namespace playback = odil::playback;
namespace robot = odil::robot;

constexpr char kTarget[] = "fuzz_recording_loader";
constexpr int kWidthPx = 8;
constexpr int kHeightPx = 6;
constexpr double kControlPeriodS = 0.1;

struct Harness {
  fs::path root;
  fs::path recording_dir;                      // What LoadRecording reads.
  std::map<std::string, std::string> frames;   // Default frame files: relative name -> bytes.
  std::map<std::string, std::string> written;  // Bytes now on disk in recording_dir.
};
Harness* g_harness = nullptr;

using odil::fuzz::Verbose;

[[noreturn]] void Finding(const std::string& what) { odil::fuzz::Finding(kTarget, what); }

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

void Put(const fs::path& path, const std::string& bytes) {
  odil::fuzz::WriteBytes(kTarget, path, bytes);
}

// The default recording's robot: a fixed joint state that follows the targets commanded.
class StubRobot : public robot::Robot {
 public:
  robot::JointState ReadJointState() override { return state_; }
  void CommandJointTargets(robot::Arm arm, const robot::ArmJoints& q_target_rad) override {
    state_.position_rad[robot::Index(arm)] = q_target_rad;
  }
  void CommandGripper(robot::Arm arm, double opening_m, double) override {
    state_.gripper_opening_m[robot::Index(arm)] = opening_m;
  }
  void WaitForNextPeriod() override { state_.stamp_s += kControlPeriodS; }
  double control_period_s() const override { return kControlPeriodS; }
  void Stop() override {}

 private:
  robot::JointState state_;
};

// The default recording's cameras: 8 x 6 px, a colour pattern and 0.5 m depth with one invalid
// pixel, so that the defaults exercise the 0 = invalid convention.
class StubCamera : public robot::RgbdCamera {
 public:
  StubCamera(std::string name, robot::CameraMount mount)
      : name_(std::move(name)),
        mount_(mount),
        intrinsics_(odil::camera::Intrinsics::FromFovY(kWidthPx, kHeightPx, 1.0)) {}
  const std::string& name() const override { return name_; }
  robot::CameraMount mount() const override { return mount_; }
  robot::Arm arm() const override { return robot::Arm::kRight; }
  odil::camera::Intrinsics intrinsics() const override { return intrinsics_; }
  odil::geometry::Pose calibrated_extrinsics() const override {
    return odil::geometry::Pose(Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5),
                                Eigen::Vector3d(0.8, 0.0, 0.6));
  }
  robot::GrabStatus Grab(odil::camera::RgbdFrame* frame) override {
    *frame = odil::camera::MakeFrame(intrinsics_, 0.01 * ++grabs_);
    frame->rgb.setTo(cv::Scalar(40 * grabs_, 20, 200));
    frame->depth_m.setTo(0.5);
    frame->depth_m.at<float>(0, 0) = 0.0f;
    return {true, ""};
  }

 private:
  std::string name_;
  robot::CameraMount mount_;
  odil::camera::Intrinsics intrinsics_;
  int grabs_ = 0;
};

// Three periods: (0) state read, both arms commanded, both cameras grabbed; (1) state read, a
// gripper command, the wrist grabbed; (2) the global camera grabbed, then a stop.
void RecordDefault(const fs::path& dir) {
  StubRobot robot_stub;
  StubCamera global_stub("global", robot::CameraMount::kEyeToHand);
  StubCamera wrist_stub("wrist", robot::CameraMount::kEyeInHand);
  playback::Recorder recorder(dir, kControlPeriodS);
  playback::RecordingRobot rec_robot(robot_stub, &recorder);
  playback::RecordingCamera global(global_stub, &recorder);
  playback::RecordingCamera wrist(wrist_stub, &recorder);
  odil::camera::RgbdFrame frame;
  (void)rec_robot.ReadJointState();
  rec_robot.CommandJointTargets(robot::Arm::kLeft, robot::ArmJoints::Constant(0.1));
  rec_robot.CommandJointTargets(robot::Arm::kRight, robot::ArmJoints::Constant(-0.1));
  (void)global.Grab(&frame);
  (void)wrist.Grab(&frame);
  rec_robot.WaitForNextPeriod();
  (void)rec_robot.ReadJointState();
  rec_robot.CommandGripper(robot::Arm::kRight, 0.02, 15.0);
  (void)wrist.Grab(&frame);
  rec_robot.WaitForNextPeriod();
  (void)global.Grab(&frame);
  rec_robot.Stop();
  recorder.Finish({{"task", "fuzz"}, {"config", "config.yaml"}}, {{"converged", false}});
}

void Setup() {
  g_harness = new Harness;
  g_harness->root = odil::fuzz::TempFolder(kTarget);
  const fs::path defaults = g_harness->root / "default";
  try {
    RecordDefault(defaults);
  } catch (const std::exception& e) {
    Finding(std::string("cannot record the default recording: ") + e.what());
  }
  for (const fs::directory_entry& entry : fs::directory_iterator(defaults / "frames")) {
    const std::string name = "frames/" + entry.path().filename().string();
    g_harness->frames[name] = Slurp(entry.path());
  }
  g_harness->recording_dir = g_harness->root / "recording";
  fs::create_directories(g_harness->recording_dir / "frames");
}

// What LoadRecording promises about anything it returns (include/odil/playback/recording.h).
void CheckLimits(const playback::Recording& rec) {
  if (rec.cameras.empty() || rec.cameras.size() > playback::kMaxCameras) {
    Finding("loaded a recording with " + std::to_string(rec.cameras.size()) + " cameras");
  }
  for (const playback::CameraInfo& c : rec.cameras) {
    const odil::camera::Intrinsics& k = c.intrinsics;
    if (k.width <= 0 || k.height <= 0 || k.width > playback::kMaxImageSidePx ||
        k.height > playback::kMaxImageSidePx ||
        std::int64_t{k.width} * k.height > playback::kMaxImagePixels) {
      Finding("loaded camera '" + c.name + "' of " + std::to_string(k.width) + " x " +
              std::to_string(k.height) + " px");
    }
  }
  if (rec.periods.empty() || rec.periods.size() > playback::kMaxPeriods) {
    Finding("loaded a recording of " + std::to_string(rec.periods.size()) + " periods");
  }
  for (const playback::Period& p : rec.periods) {
    for (const playback::FrameRef& f : p.frames) {
      if (f.camera < 0 || f.camera >= static_cast<int>(rec.cameras.size())) {
        Finding("loaded a frame of camera index " + std::to_string(f.camera));
      }
    }
  }
}

// Reads every frame, then plays the recording back issuing the recorded commands.
void ReadFramesAndPlay(const playback::Recording& rec) {
  const fs::path& dir = g_harness->recording_dir;
  for (const playback::Period& p : rec.periods) {
    for (const playback::FrameRef& f : p.frames) (void)playback::LoadFrame(dir, rec, f);
  }
  playback::PlaybackRobot robot_now(rec);
  std::vector<std::unique_ptr<playback::PlaybackCamera>> cameras;
  for (const playback::CameraInfo& c : rec.cameras) {
    cameras.push_back(std::make_unique<playback::PlaybackCamera>(dir, rec, c.name, robot_now));
  }
  for (std::size_t k = 0; k < rec.periods.size(); ++k) {
    const playback::Period& p = rec.periods[k];
    const robot::JointState state = robot_now.ReadJointState();
    if (p.has_joint_state && (state.stamp_s != p.joint_state.stamp_s ||
                              state.position_rad[0] != p.joint_state.position_rad[0] ||
                              state.position_rad[1] != p.joint_state.position_rad[1])) {
      Finding("period " + std::to_string(k) + ": the joint state served is not the recorded one");
    }
    for (const auto& camera : cameras) {
      odil::camera::RgbdFrame frame;
      (void)camera->Grab(&frame);  // A period without a frame of this camera fails: expected.
    }
    for (const playback::JointCommand& c : p.joint_commands) {
      robot_now.CommandJointTargets(c.arm, c.q_target_rad);
    }
    for (const playback::GripperCommand& c : p.gripper_commands) {
      robot_now.CommandGripper(c.arm, c.opening_m, c.max_force_n);
    }
    if (p.stop) robot_now.Stop();
    if (k + 1 < rec.periods.size()) robot_now.WaitForNextPeriod();
  }
  const playback::PlaybackComparison c = playback::ComparePlayback(rec, robot_now, 0.0);
  if (!c.reproduced()) {
    Finding("issuing the recorded commands did not reproduce the recording: period " +
            std::to_string(c.first_divergent_period) + ": " + c.divergence);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (g_harness == nullptr) Setup();
  std::map<std::string, std::string> sections;
  const std::string manifest =
      odil::fuzz::SplitSections(std::string(reinterpret_cast<const char*>(data), size), &sections);
  // Only files whose bytes change are rewritten: most inputs leave every frame as it was.
  for (const auto& [name, default_bytes] : g_harness->frames) {
    const auto section = sections.find(name);
    const std::string& bytes = section == sections.end() ? default_bytes : section->second;
    auto [on_disk, first_time] = g_harness->written.try_emplace(name);
    if (first_time || on_disk->second != bytes) {
      Put(g_harness->recording_dir / name, bytes);
      on_disk->second = bytes;
    }
  }
  Put(g_harness->recording_dir / "recording.json", manifest);

  const char* stage = "LoadRecording";
  try {
    const playback::Recording rec = playback::LoadRecording(g_harness->recording_dir);
    CheckLimits(rec);
    stage = "LoadFrame or the playback";
    ReadFramesAndPlay(rec);
  } catch (const odil::config::ConfigError& e) {
    // The documented way to refuse a bad recording.
    if (Verbose()) std::fprintf(stderr, "fuzz_recording_loader: refused: %s\n", e.what());
    return 0;
  } catch (const std::exception& e) {
    Finding(std::string(stage) + " threw " + typeid(e).name() +
            " instead of config::ConfigError: " + e.what());
  } catch (...) {
    Finding(std::string(stage) + " threw something that is not a std::exception");
  }
  if (Verbose()) std::fprintf(stderr, "fuzz_recording_loader: loaded, read and played back\n");
  return 0;
}
