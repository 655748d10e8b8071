#pragma once
// The simulated world: a MuJoCo model of the dual-arm robot, table, cameras and objects,
// stepped at a fine physics rate with a joint position servo per arm. It is the only place
// that holds ground truth; the controller reaches it only through sim::SimRobot and
// sim::SimCamera (the robot::Robot / robot::RgbdCamera interfaces). The evaluator and the
// demonstrator (the stand-in for a human teacher) may read ground truth directly.

#include <mujoco/mujoco.h>

#include <array>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "odil/camera/depth_noise.h"
#include "odil/camera/rgbd_frame.h"
#include "odil/geometry/pose.h"
#include "odil/robot/description.h"
#include "odil/robot/rgbd_camera.h"
#include "odil/sim/mjcf.h"
#include "odil/sim/renderer.h"
#include "odil/sim/scene.h"

namespace odil::sim {

/// A camera model: sensor resolution, field of view and noise (docs/camera.md for sources).
/// The intrinsics of its images are camera::Intrinsics::FromFovY(width, height, fovy).
struct CameraModel {
  std::string name;
  int width = 0;   ///< px, [kMinImageSize, kMaxImageSize]; the MuJoCo camera renders this size.
  int height = 0;  ///< px, same bounds.
  double fovy_deg = 0.0;  ///< Vertical field of view (deg), in (1, 179).
  camera::DepthNoiseModel depth_noise;
  camera::RgbNoiseModel rgb_noise;

  /// Bounds of width and height (px): below 16 px no feature detector finds anything; above
  /// 8192 px MuJoCo's offscreen buffer (width x height x 4 bytes per pass) passes 256 MB.
  static constexpr int kMinImageSize = 16;
  static constexpr int kMaxImageSize = 8192;
  static constexpr double kMinFovyDeg = 1.0;    ///< Exclusive: a pinhole needs 0 < fovy < 180.
  static constexpr double kMaxFovyDeg = 179.0;  ///< Exclusive.

  /// Throws config::ConfigError naming `what` (e.g. "cameras.d405") and the field, including
  /// the noise models' own Validate() messages (e.g. "cameras.d405.depth_noise: ...").
  void Validate(const std::string& what) const;
};
/// The preset "d415" (global, 1280x720) or "d405" (wrist, 848x480), independent of any
/// WorldOptions; throws std::invalid_argument naming the unknown model.
CameraModel CameraModelByName(const std::string& name);

/// The camera models a scene (global camera) and the robot description (wrist cameras) may name,
/// by name. Defaults: the presets of CameraModelByName, so a world built without configuration
/// has the paper's cameras; `world.cameras` in the config changes them (docs/config.md,
/// docs/camera.md).
struct CameraModels {
  CameraModel d415 = CameraModelByName("d415");  ///< Global camera Cg (RealSense D415-like).
  CameraModel d405 = CameraModelByName("d405");  ///< Wrist camera Cw (RealSense D405-like).

  /// The model called `name` ("d415" or "d405"); throws std::invalid_argument naming an
  /// unknown model and the known ones.
  const CameraModel& ByName(const std::string& name) const;
  /// Both models' Validate(), prefixed "cameras.d415" / "cameras.d405".
  void Validate() const;
};

/// Error of the hand-eye calibration given to the controller: the calibrated extrinsics are
/// the true ones composed with a fixed perturbation of exactly these magnitudes in random
/// directions (seeded), X_calibrated = X_true * Exp(δ).
struct CalibrationError {
  double translation_m = 0.0;
  double rotation_rad = 0.0;
  void Validate(const std::string& what) const;
};

struct WorldOptions {
  std::uint64_t seed = 0;
  double control_period_s = 0.1;  ///< The paper commands the robot at 10 Hz.
  MjcfOptions mjcf;
  RenderOptions render;
  bool sensor_noise = true;       ///< Depth and RGB noise on every captured frame.
  /// Defaults: a few mm / ~1 deg for the wrist camera and ~1 cm / ~2 deg for the global
  /// camera, the imprecision a quick hand-eye calibration leaves.
  CalibrationError wrist_calibration_error{0.003, 1.0 * M_PI / 180.0};
  CalibrationError global_calibration_error{0.01, 2.0 * M_PI / 180.0};
  /// Resolution, field of view and noise of each camera model; every camera slot of the World
  /// takes its model from here by the name its scene / robot description gives.
  CameraModels cameras;
  void Validate() const;
};

/// What a camera produced: the frame the controller may see, plus the evaluator's labels.
struct Capture {
  camera::RgbdFrame frame;  ///< Noisy RGB-D (if noise is on).
  cv::Mat task_mask;        ///< CV_8UC1, 255 on pixels of task objects (empty if not asked).
  cv::Mat object_ids;       ///< CV_32SC1, index into scene objects per pixel, -1 elsewhere.
};

class World {
 public:
  /// Builds and loads the model. Throws std::runtime_error with MuJoCo's message if the model
  /// does not compile (e.g. a broken object fragment) and config::ConfigError for bad options.
  World(robot::RobotDescription robot, SceneDescription scene, WorldOptions options);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  const robot::RobotDescription& robot_description() const { return robot_; }
  const SceneDescription& scene() const { return scene_; }
  const WorldOptions& options() const { return options_; }
  const mjModel* model() const { return model_; }
  const mjData* data() const { return data_; }
  double time_s() const;
  /// The first warning MuJoCo raised while stepping (a full contact buffer, an unstable
  /// simulation, bad inertia), with the simulation time: "" while the physics is sound. The
  /// evaluator must not score a broken simulation as a task result: trial::RunTrial fails the
  /// trial with stage "physics" and this text (docs/scenes.md, "Physics that cannot silently
  /// break").
  const std::string& physics_problem() const { return physics_problem_; }

  // --- Physics and the low-level servo -------------------------------------------------
  /// Advances physics by one control period (interpolating the joint targets).
  void AdvanceControlPeriod();
  /// Advances physics by `duration_s` (rounded to whole physics steps).
  void Advance(double duration_s);
  /// Sets a new joint target; reached by the end of the current control period if the
  /// velocity limits allow (linear interpolation, clamped to limits).
  void SetArmTarget(robot::Arm arm, const robot::ArmJoints& q_target_rad);
  void SetGripperTarget(robot::Arm arm, double opening_m, double max_force_n);
  robot::JointState joint_state() const;
  /// Places an arm at a configuration at rest (scene set-up; not for controllers).
  void ResetArm(robot::Arm arm, const robot::ArmJoints& q_rad);
  /// Sets the gripper opening at rest (scene set-up).
  void ResetGripper(robot::Arm arm, double opening_m);

  // --- Cameras --------------------------------------------------------------------------
  /// Cameras: index 0 is the global camera, then the wrist camera(s).
  int num_cameras() const { return static_cast<int>(cameras_.size()); }
  int CameraIndex(const std::string& name) const;  ///< -1 if unknown.
  const std::string& camera_name(int index) const;
  robot::CameraMount camera_mount(int index) const;
  robot::Arm camera_arm(int index) const;
  camera::Intrinsics camera_intrinsics(int index) const;
  /// The camera's model, as taken from options().cameras.
  const CameraModel& camera_model(int index) const;
  /// The calibrated (imprecise) extrinsics the controller is given: X_RC or X_EC.
  geometry::Pose calibrated_extrinsics(int index) const;
  /// Renders camera `index` now. `with_labels` adds the task mask and object ids (evaluator
  /// and demonstrator only).
  Capture CaptureCamera(int index, bool with_labels);

  /// A view of the whole workcell from the "overview" camera, for people (reports, videos);
  /// not a sensor. RGB, noise-free.
  cv::Mat RenderOverview(int width = 1280, int height = 720);

  // --- Ground truth (evaluator / demonstrator only) -------------------------------------
  geometry::Pose X_WR() const { return robot_.X_WR; }
  /// True camera optical frame (OpenCV convention) in R, and for wrist cameras also in E.
  geometry::Pose TrueCameraPoseInRobot(int index) const;
  geometry::Pose TrueCameraExtrinsics(int index) const;
  /// True pose of the TCP (E) of an arm in R.
  geometry::Pose TcpPoseInRobot(robot::Arm arm) const;
  /// Pose of body `name` in R (objects, links).
  geometry::Pose BodyPoseInRobot(const std::string& body_name) const;
  geometry::Pose ObjectPose(const std::string& object_name) const;
  /// Moves a free object (at rest) to X_RO.
  void SetObjectPose(const std::string& object_name, const geometry::Pose& X_RO);

 private:
  void Step();
  void NotePhysicsWarnings();  // Keeps the first warning MuJoCo raised (physics_problem_).
  void ComputeControls();
  void ForgetSolverWarmstart();
  int BodyId(const std::string& name) const;

  struct CameraSlot {
    std::string name;
    int mj_camera_id = -1;
    robot::CameraMount mount = robot::CameraMount::kEyeToHand;
    robot::Arm arm = robot::Arm::kRight;
    CameraModel model;
    camera::Intrinsics intrinsics;
    geometry::Pose X_true;        ///< X_RC or X_EC.
    geometry::Pose X_calibrated;
  };
  struct ArmServo {
    std::array<int, robot::kArmDof> qpos_adr{};
    std::array<int, robot::kArmDof> dof_adr{};
    std::array<int, robot::kArmDof> actuator{};
    std::array<int, 2> finger_qpos_adr{};
    std::array<int, 2> finger_actuator{};
    robot::ArmJoints start, goal, lower, upper, max_velocity;
    robot::ArmJoints reference_velocity = robot::ArmJoints::Zero();
    double segment_start_s = 0.0;
    int tcp_site = -1;
  };

  robot::RobotDescription robot_;
  SceneDescription scene_;
  WorldOptions options_;
  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
  std::string physics_problem_;
  std::unique_ptr<Renderer> renderer_;
  std::vector<CameraSlot> cameras_;
  std::array<ArmServo, robot::kNumArms> servos_;
  std::vector<int> geom_to_object_;  ///< Scene object index per geom, -1 for others.
  std::mt19937_64 noise_rng_;
};

}  // namespace odil::sim
