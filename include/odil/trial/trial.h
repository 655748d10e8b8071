#pragma once
// One test trial of a task, end to end (paper Sections III-B to IV-B): a fresh simulated world,
// the task's objects placed by the test condition (seeded), a visual servo (ODIL's 3-VS or a
// baseline) bringing the servo arm back to the bottleneck from the recorded demonstration alone,
// the demonstrated coordinated trajectory adapted by the estimated dX_RO (Eq. 1) and executed,
// and the evaluator's verdict.
//
// The controller side (servo, adaptation, execution) sees only robot::Robot / robot::RgbdCamera
// and the demo. Ground truth is read here only for set-up (placing objects, the baselines'
// start near the bottleneck, as the paper placed them by hand) and for the evaluation.

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "odil/coordination/adapt.h"
#include "odil/demo/demonstration.h"
#include "odil/kinematics/arm_model.h"
#include "odil/servo/dinobot_servo.h"
#include "odil/servo/global_open_loop_servo.h"
#include "odil/servo/robotap_servo.h"
#include "odil/servo/servo_runner.h"
#include "odil/servo/three_stage_servo.h"
#include "odil/sim/world.h"
#include "odil/tasks/evaluator.h"
#include "odil/tasks/task_spec.h"
#include "odil/tasks/test_placement.h"

namespace odil::trial {

/// The visual servo of a trial: ODIL or one of the paper's baselines (docs/baselines.md).
enum class Method { kOdil, kFgrIcp, kDinoBot, kRoboTap };
const char* ToString(Method method);
/// "odil", "fgr_icp", "dinobot", "robotap"; throws std::invalid_argument otherwise.
Method MethodFromString(const std::string& name);

/// Where a running trial is, once per control period (TrialOptions::on_status).
struct TrialStatus {
  enum class Phase { kServo, kExecute };
  Phase phase = Phase::kServo;
  /// Robot time in this phase (s) and its bound: the servo's timeout, or the adapted
  /// trajectory's duration. The servo usually ends well before its bound (converged).
  double t_s = 0.0;
  double bound_s = 0.0;
  servo::Stage stage = servo::Stage::kStage1;  ///< Servo phase only.
  /// The servo's own error measure (StepRecord::error_*), its wrist matches / inliers and the
  /// step's compute time.
  double error_m = 0.0;
  double error_rad = 0.0;
  int wrist_matches = 0;
  int wrist_inliers = 0;
  double compute_ms = 0.0;
};

struct TrialOptions {
  tasks::Condition condition = tasks::Condition::k4Dof;
  Method method = Method::kOdil;
  /// Seeds the placement and the world (sensor noise, calibration error direction).
  std::uint64_t seed = 0;
  sim::WorldOptions world;  ///< Its seed is replaced by `seed`.
  servo::ThreeStageServoOptions servo;
  /// The baselines' options (docs/baselines.md); six_dof and control_period_s are set by the
  /// trial (condition, world rate), as for `servo`.
  servo::GlobalOpenLoopServoOptions fgr_icp;
  servo::DinoBotServoOptions dinobot;
  servo::RoboTapServoOptions robotap;
  coordination::AdaptOptions adapt;
  /// The wrist-only baselines start as a person would place them by hand (the paper:
  /// "approximately 10 cm above the bottleneck", Section IV-B): this far above the true test
  /// bottleneck (m), moved by a uniform planar offset within ±baseline_start_xy_m, tilted by a
  /// uniform angle up to baseline_start_tilt_rad about a random horizontal axis and turned by a
  /// uniform yaw within ±baseline_start_yaw_rad about R's z (seeded by the trial seed; the same
  /// draw for every baseline). All zero but the height: the exact bottleneck pose, 10 cm up.
  double baseline_start_height_m = 0.10;
  double baseline_start_xy_m = 0.02;
  double baseline_start_tilt_rad = 3.0 * M_PI / 180.0;
  double baseline_start_yaw_rad = 12.0 * M_PI / 180.0;
  /// Keep every captured frame's RGB (for a video); memory grows by ~1.2 MB per frame.
  bool keep_frames = false;
  /// If not empty, the servo phase is recorded into this folder (docs/playback.md): every frame
  /// grabbed, joint state read and command sent, plus config.yaml, for `odil playback`. The
  /// folder must not exist or be empty.
  std::string record_dir;
  /// Where the demo was loaded from, written into the recording's source.
  std::string record_demo_path;
  const std::atomic<bool>* stop = nullptr;  ///< Set to interrupt (Ctrl-C).
  /// If set, called every control period of the servo and of the replay (progress displays:
  /// `odil run`'s status line). Called on the trial's thread; keep it cheap.
  std::function<void(const TrialStatus&)> on_status;
};

/// Where the wrist-only baselines start (in R) for a trial whose true test bottleneck is
/// X_RBt_true: TrialOptions::baseline_start_*, drawn from `seed` alone.
geometry::Pose BaselineStartPose(const geometry::Pose& X_RBt_true, const TrialOptions& options,
                                 std::uint64_t seed);

/// The servo timeout of `options.method` (robot time, s).
double ServoTimeout(const TrialOptions& options);

/// A captured frame kept for the report: RGB plus what the controller used it for.
struct KeyFrame {
  std::string label;  ///< "global_final", "wrist_final", ...
  cv::Mat rgb;        ///< CV_8UC3, RGB order.
  /// What the servo matched on this frame against the bottleneck image (StepRecord); empty
  /// when nothing was, or for frames after the servo.
  servo::PixelPairs pairs;
};

/// Both cameras when something began or ended (a servo stage, the replay), for the report's
/// strip of key frames; an image is empty where that camera had not been read yet.
struct StageFrame {
  std::string label;  ///< e.g. "stage2 begins", "servo ends", "after the replay".
  double t_s = 0.0;   ///< Robot time.
  cv::Mat global_rgb;
  cv::Mat wrist_rgb;
  /// What the step that read each frame matched on it (StepRecord); empty when it matched
  /// nothing there (a frame only carried over, or after the servo).
  servo::PixelPairs global_pairs;
  servo::PixelPairs wrist_pairs;
  /// When each frame was read (robot time): a camera read only now and then (ODIL's global
  /// camera after stage 1) shows an older frame than t_s. NaN where the image is empty.
  double global_t_s = std::numeric_limits<double>::quiet_NaN();
  double wrist_t_s = std::numeric_limits<double>::quiet_NaN();
};

/// Per-step frames for the video: both cameras at one step.
struct VideoFrame {
  double t_s = 0.0;
  std::string stage;
  cv::Mat global_rgb, wrist_rgb;  ///< May be empty (not captured that step).
};

struct TrialResult {
  std::string task;
  Method method = Method::kOdil;
  tasks::Condition condition = tasks::Condition::k4Dof;
  std::uint64_t seed = 0;
  bool success = false;
  /// "setup", "servo", "adapt", "execute", "task", "physics" (a MuJoCo warning), "collision"
  /// (the arms touched each other), "dropped" (a hand lost what the task says it holds) or ""
  /// (success / interrupted); and why.
  std::string failure_stage;
  std::string failure_reason;
  bool interrupted = false;

  tasks::TestPlacement placement;
  servo::ServoRunResult servo;
  /// Evaluator: the true TCP pose when the servo stopped vs the true test bottleneck.
  double servo_error_m = 0.0;
  double servo_error_rad = 0.0;
  /// The servo's dX_RO (Eq. 1) vs the true one (task object's pose change).
  double dX_RO_error_m = 0.0;
  double dX_RO_error_rad = 0.0;
  coordination::AdaptStatus adapt_status = coordination::AdaptStatus::kInvalidInput;
  std::vector<coordination::Phase> phases;
  double execution_s = 0.0;  ///< Robot time of the replay.
  tasks::Outcome outcome;
  /// Evaluator: ground-truth poses in R when the evaluation ended, of every scene object and of
  /// both TCPs ("tcp_left", "tcp_right"): how an object sat in a grasp when a task failed.
  std::vector<std::pair<std::string, geometry::Pose>> final_poses_true;
  double wall_s = 0.0;  ///< The whole trial, set-up included.
  std::vector<KeyFrame> key_frames;
  std::vector<StageFrame> stage_frames;  ///< In time order; always kept (a handful).
  std::vector<VideoFrame> video;
};

/// Progress: a short line per notable moment ("stage 2 at 3.1 s", "executing 12.0 s", ...).
using TrialProgress = std::function<void(const std::string& what)>;

/// Runs one trial. Throws config::ConfigError / std::invalid_argument only for bad inputs (a
/// demo that does not belong to the task, options out of range); everything that can go wrong
/// in the trial itself is in the result.
TrialResult RunTrial(const demo::Demonstration& demo, const tasks::TaskSpec& task,
                     const TrialOptions& options, const TrialProgress& progress = nullptr);

/// Refuses a trial whose cameras do not take the demonstration's images: the servo compares the
/// live global and wrist frames with the demo's bottleneck frames (features, homography, masks,
/// the demo's depth lifted with the demo's intrinsics), so the size and pinhole intrinsics (fx,
/// fy, cx, cy) of `world`'s global camera (index 0) and wrist camera (index 1), as set by
/// WorldOptions::cameras, must equal those recorded in the demo (demo.yaml,
/// `cameras.*.intrinsics`) to kIntrinsicsTolerancePx. Throws std::invalid_argument naming the
/// camera, its model's config key and both values. Noise parameters may differ freely.
void CheckCamerasMatchDemo(const demo::Demonstration& demo, const sim::World& world);
/// demo.yaml stores the shortest round-trip decimal, so a demo recorded with the same camera
/// reads back exactly; the tolerance only forgives hand-written values rounded to 1e-6 px.
constexpr double kIntrinsicsTolerancePx = 1e-6;

/// The servo's view of a demonstration (what ThreeStageServo and the baselines are built from).
servo::BottleneckViews ViewsFromDemo(const demo::Demonstration& demo);

/// The visual servo of `options.method` as RunTrial builds it (6-DoF control under 6dof+),
/// for the playback of a recorded trial (`odil playback`).
std::unique_ptr<servo::VisualServo> MakeServo(const servo::BottleneckViews& views,
                                              const kinematics::ArmModel& model,
                                              const TrialOptions& options);

/// The collision model's options the trial's adaptation uses (and `odil task check` with it):
/// 2 mm of padding, not the planner's default 5 mm (trial.cc says why).
planning::CollisionModelOptions AdaptCollisionOptions();

}  // namespace odil::trial
