#pragma once
// The simulated world: a MuJoCo model of the dual-arm robot, table, cameras and objects,
// stepped at a fine physics rate with a joint position servo per arm. It is the only place
// that holds ground truth; the controller reaches it only through sim::SimRobot and
// sim::SimCamera (the robot::Robot / robot::RgbdCamera interfaces). The evaluator and the
// demonstrator (the stand-in for a human teacher) may read ground truth directly.

#include <mujoco/mujoco.h>

#include <array>
#include <atomic>
#include <deque>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "odil/camera/depth_noise.h"
#include "odil/camera/rgbd_frame.h"
#include "odil/geometry/pose.h"
#include "odil/robot/description.h"
#include "odil/robot/rgbd_camera.h"
#include "odil/sim/mjcf.h"
#include "odil/sim/reality.h"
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
  /// The effects of real hardware (reality.h, docs/reality-gap.md); RealityOptions::Ideal()
  /// for the ideal world.
  RealityOptions reality;
  /// Plain task objects (issue 21): the task objects, and every object of the same kind (the
  /// look-alike distractor), are drawn in one colour with no print (ObjectInstance::plain).
  /// A demo records it in its lab (LabDescription); a trial in the other kind of world is
  /// refused.
  bool plain_task_objects = false;
  /// Not configuration: a flag (Ctrl-C, SIGTERM) that ends the World's construction between
  /// its parts with WorldBuildInterrupted (mjcf.h). Not owned; may be null.
  const std::atomic<bool>* stop = nullptr;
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
  /// does not compile (e.g. a broken object fragment), config::ConfigError for bad options and
  /// WorldBuildInterrupted once options.stop is set.
  World(robot::RobotDescription robot, SceneDescription scene, WorldOptions options);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  const robot::RobotDescription& robot_description() const { return robot_; }
  const SceneDescription& scene() const { return scene_; }
  const WorldOptions& options() const { return options_; }
  /// The robot instance and cameras (reality.h, "the lab") in one line: robot_seed and the
  /// fixed errors that are on, e.g. "robot_seed 1; kinematic errors 0.0005 rad, 0.0002 m;
  /// intrinsics error 0.01, 3 px". A demo records it; a trial on another lab is refused.
  std::string LabDescription() const;
  const mjModel* model() const { return model_; }
  const mjData* data() const { return data_; }
  double time_s() const;
  /// The first warning MuJoCo raised while stepping (a full contact buffer, an unstable
  /// simulation, bad inertia), with the simulation time: "" while the physics is sound. The
  /// evaluator must not score a broken simulation as a task result: trial::RunTrial fails the
  /// trial with stage "physics" and this text (docs/scenes.md, "Physics that cannot silently
  /// break").
  const std::string& physics_problem() const { return physics_problem_; }
  /// The first contact between the two arms (reality.hands.arm_collisions), e.g. "the arms
  /// collided at t = 3.120 s: left/link6 and right/finger_a"; "" if they never touched. The
  /// evaluator reports it as its own failure cause ("collision").
  const std::string& arm_collision() const { return arm_collision_; }

  /// One contact of an arm, or of what it carries, with the rest of the world.
  struct ArmContact {
    std::string geom;          ///< The arm's geom or the carried object's, e.g. "right/link6".
    std::string other_geom;    ///< What it touches: the other arm, the table, an object's geom.
    std::string other_object;  ///< That geom's scene object; "" for the table, walls, the arms.
    double depth_m = 0.0;      ///< Penetration, > 0.
  };
  /// The contacts, as of the last mj_forward (e.g. after ResetArm), deeper than min_depth_m
  /// between the geoms of `arm` or of the scene objects named in `carried` and every other
  /// geom; an object touching the arm that carries it is not counted. Deepest first. For
  /// checking a pose without the physics (`odil task check`: the servo arm at a test
  /// bottleneck). Throws std::invalid_argument for a name in `carried` that is not an object.
  std::vector<ArmContact> ArmContacts(robot::Arm arm, const std::vector<std::string>& carried,
                                      double min_depth_m = 1e-4) const;

  // --- Physics and the low-level servo -------------------------------------------------
  /// Advances physics by one control period (interpolating the joint targets).
  void AdvanceControlPeriod();
  /// Advances physics by `duration_s` (rounded to whole physics steps).
  void Advance(double duration_s);
  /// Sets a new joint target; reached by the end of the current control period if the
  /// velocity limits allow (linear interpolation, clamped to limits).
  void SetArmTarget(robot::Arm arm, const robot::ArmJoints& q_target_rad);
  void SetGripperTarget(robot::Arm arm, double opening_m, double max_force_n);
  /// The opening the gripper is commanded to (m; what SetGripperTarget set, within the travel).
  double gripper_target_opening_m(robot::Arm arm) const;
  /// The joint readings (what the robot's encoders report, reality.robot: zero offsets,
  /// quantisation, noise), stamped with the simulation time: one sample per instant (reads at
  /// the same time return the same values; each new instant draws new read noise).
  robot::JointState joint_state();
  /// Places an arm at rest where its encoders read `q_rad` (scene set-up; not for controllers).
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
  /// The intrinsics the camera reports (and the controller uses): the true ones with the
  /// factory-calibration error of reality.cameras.
  camera::Intrinsics camera_intrinsics(int index) const;
  /// The intrinsics the images are rendered with (evaluator only).
  camera::Intrinsics true_camera_intrinsics(int index) const;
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
  /// True pose of the TCP in R with the arm where its encoders would read `q_reading_rad`
  /// (the robot's kinematic errors included; the world is not changed). The evaluator's way
  /// from a demonstration's recorded bottleneck_state to where the TCP truly was.
  geometry::Pose TrueTcpPoseAtReading(robot::Arm arm, const robot::ArmJoints& q_reading_rad) const;
  /// The robot instance's joint zero offsets δ (reading = true + δ), zero when
  /// reality.robot.kinematic_errors is off.
  const robot::ArmJoints& joint_offsets(robot::Arm arm) const {
    return servos_[robot::Index(arm)].offset;
  }
  /// Pose of body `name` in R (objects, links).
  geometry::Pose BodyPoseInRobot(const std::string& body_name) const;
  geometry::Pose ObjectPose(const std::string& object_name) const;
  /// Moves a free object (at rest) to X_RO.
  void SetObjectPose(const std::string& object_name, const geometry::Pose& X_RO);

 private:
  void Step();
  void NotePhysicsWarnings();  // Keeps the first warning MuJoCo raised (physics_problem_).
  void NoteArmCollision();     // Keeps the first contact between the arms (arm_collision_).
  void ComputeControls();
  void ForgetSolverWarmstart();
  int BodyId(const std::string& name) const;
  void DrawLabErrors();  // reality: the robot instance's and the cameras' fixed errors.
  struct ArmServo;
  void StartSegment(ArmServo& s, const robot::ArmJoints& goal_true_rad, double t_s);
  void ApplyDueCommands();
  void RememberState();  // Appends qpos to history_ (frame age, motion blur).
  // After a set-up teleport: no frame shows the state before it, no reading is reused.
  void ForgetHistory() {
    history_.clear();
    last_reading_.reset();
  }
  // Poses the scratch data at the state closest to (not after) t_s from history_ (or now).
  void PoseScratchAt(double t_s) const;

  struct CameraSlot {
    std::string name;
    int mj_camera_id = -1;
    robot::CameraMount mount = robot::CameraMount::kEyeToHand;
    robot::Arm arm = robot::Arm::kRight;
    CameraModel model;
    camera::Intrinsics intrinsics;       ///< Reported (with the factory-calibration error).
    camera::Intrinsics true_intrinsics;  ///< Rendered.
    double age_s = 0.0;                  ///< reality.timing frame age of this camera.
    Eigen::Vector3d channel_gain = Eigen::Vector3d::Ones();  ///< Exposure x white balance (RGB).
    geometry::Pose X_true;        ///< X_RC or X_EC.
    geometry::Pose X_calibrated;
  };
  struct ArmServo {
    std::array<int, robot::kArmDof> qpos_adr{};
    std::array<int, robot::kArmDof> dof_adr{};
    std::array<int, robot::kArmDof> actuator{};
    std::array<int, 2> finger_qpos_adr{};
    std::array<int, 2> finger_actuator{};
    // start, goal, filtered: the joint controller's reference, in true joint angles.
    robot::ArmJoints start, goal, lower, upper, max_velocity;
    robot::ArmJoints filtered = robot::ArmJoints::Zero();  ///< After the reference low-pass.
    robot::ArmJoints reference_velocity = robot::ArmJoints::Zero();
    robot::ArmJoints offset = robot::ArmJoints::Zero();  ///< Encoder zero offsets δ.
    double segment_start_s = 0.0;
    int tcp_site = -1;
    /// Targets sent but not yet in effect (dead time): when each takes effect, true angles.
    std::deque<std::pair<double, robot::ArmJoints>> pending;
  };
  struct Snapshot {
    double t_s = 0.0;
    std::vector<double> qpos;
  };

  robot::RobotDescription robot_;
  SceneDescription scene_;
  WorldOptions options_;
  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
  std::string physics_problem_;
  std::string arm_collision_;
  std::vector<int> geom_arm_;  ///< Arm index per geom (its name's prefix), -1 for others.
  std::unique_ptr<Renderer> renderer_;
  std::vector<CameraSlot> cameras_;
  std::array<ArmServo, robot::kNumArms> servos_;
  std::vector<int> geom_to_object_;  ///< Scene object index per geom, -1 for others.
  std::mt19937_64 noise_rng_;
  std::mt19937_64 reading_rng_;                    ///< Joint read noise.
  std::optional<robot::JointState> last_reading_;  ///< The sample of this instant.
  std::deque<Snapshot> history_;                   ///< Recent states, for frames with an age.
  double history_span_s_ = 0.0;                    ///< How far back history_ must reach.
  mjData* scratch_ = nullptr;                      ///< For past states and what-if kinematics.
};

}  // namespace odil::sim
