#include "odil/sim/world.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "odil/config/yaml_node.h"
#include "odil/geometry/so3.h"
#include "odil/sim/mujoco_conversions.h"

namespace odil::sim {

using geometry::Pose;
using robot::Arm;
using robot::ArmJoints;
using robot::kArmDof;

CameraModel CameraModelByName(const std::string& name) {
  // Resolutions and fields of view: Intel RealSense D400 series datasheet (colour stream of the
  // D415: 1280x720, 69.4 x 42.5 deg; D405: 848x480, 87 x 58 deg). Noise: camera::DepthNoiseModel.
  CameraModel m;
  m.name = name;
  if (name == "d415") {
    m.width = 1280;
    m.height = 720;
    m.fovy_deg = 42.5;
    m.depth_noise = camera::DepthNoiseModel::D415();
    m.rgb_noise = camera::RgbNoiseModel::D415();
  } else if (name == "d405") {
    m.width = 848;
    m.height = 480;
    m.fovy_deg = 58.0;
    m.depth_noise = camera::DepthNoiseModel::D405();
    m.rgb_noise = camera::RgbNoiseModel::D405();
  } else {
    throw std::invalid_argument("unknown camera model '" + name + "' (expected d415 or d405)");
  }
  return m;
}

void CameraModel::Validate(const std::string& what) const {
  if (!(width >= kMinImageSize && width <= kMaxImageSize)) {
    throw config::ConfigError(what + ".width must be within [" + std::to_string(kMinImageSize) +
                              ", " + std::to_string(kMaxImageSize) + "] px, got " +
                              std::to_string(width));
  }
  if (!(height >= kMinImageSize && height <= kMaxImageSize)) {
    throw config::ConfigError(what + ".height must be within [" + std::to_string(kMinImageSize) +
                              ", " + std::to_string(kMaxImageSize) + "] px, got " +
                              std::to_string(height));
  }
  if (!(fovy_deg > kMinFovyDeg && fovy_deg < kMaxFovyDeg)) {
    throw config::ConfigError(what + ".fovy_deg must be within (1, 179) deg, got " +
                              std::to_string(fovy_deg));
  }
  // The noise models name their own field ("DepthNoiseModel.max_range_m: ..."); say which
  // camera's.
  try {
    depth_noise.Validate();
  } catch (const std::invalid_argument& e) {
    throw config::ConfigError(what + ".depth_noise: " + e.what());
  }
  try {
    rgb_noise.Validate();
  } catch (const std::invalid_argument& e) {
    throw config::ConfigError(what + ".rgb_noise: " + e.what());
  }
}

const CameraModel& CameraModels::ByName(const std::string& name) const {
  if (name == "d415") return d415;
  if (name == "d405") return d405;
  throw std::invalid_argument("unknown camera model '" + name +
                              "' (world.cameras has d415 and d405)");
}

void CameraModels::Validate() const {
  d415.Validate("cameras.d415");
  d405.Validate("cameras.d405");
}

void CalibrationError::Validate(const std::string& what) const {
  if (!(translation_m >= 0.0 && translation_m < 0.5)) {
    throw config::ConfigError(what + ".translation_m must be within [0, 0.5) m");
  }
  if (!(rotation_rad >= 0.0 && rotation_rad < M_PI / 2)) {
    throw config::ConfigError(what + ".rotation_rad must be within [0, pi/2) rad");
  }
}

void WorldOptions::Validate() const {
  if (!(control_period_s >= 0.005 && control_period_s <= 1.0)) {
    throw config::ConfigError("control_period_s must be within [0.005, 1] s");
  }
  // 0.1 ms at least: 1e-7 s made a run that never ended (issue 23).
  if (!(mjcf.timestep_s >= 1e-4 && mjcf.timestep_s <= control_period_s)) {
    throw config::ConfigError("physics timestep must be within [1e-4 s, the control period]");
  }
  wrist_calibration_error.Validate("wrist_calibration_error");
  global_calibration_error.Validate("global_calibration_error");
  render.Validate();
  cameras.Validate();
}

namespace {

// A random unit vector (uniform on the sphere).
Eigen::Vector3d RandomDirection(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d v(n(rng), n(rng), n(rng));
  return v.norm() > 1e-12 ? v.normalized() : Eigen::Vector3d::UnitX();
}

Pose Perturb(const Pose& X, const CalibrationError& e, std::mt19937_64& rng) {
  const Eigen::Vector3d dt = e.translation_m * RandomDirection(rng);
  const Eigen::Vector3d dr = e.rotation_rad * RandomDirection(rng);
  return X * Pose(geometry::ExpSO3(dr), dt);
}

// MuJoCo's default warning handler appends to MUJOCO_LOG.TXT in the working directory, which
// would litter a user's folder; route warnings to stderr instead.
void PrintMujocoWarning(const char* message) { std::fprintf(stderr, "odil: MuJoCo: %s\n", message); }

// MuJoCo's default error handler prints "Press Enter to exit", waits on stdin and exits (after
// writing MUJOCO_LOG.TXT into the working directory); a user's run must instead end with an
// error that names the problem, its output folder cleaned up. MuJoCo's C code unwinds (checked
// with a scene allocation of 2e9 geoms).
[[noreturn]] void ThrowMujocoError(const char* message) {
  throw std::runtime_error(std::string("MuJoCo error: ") + message);
}

struct VfsDeleter {
  void operator()(mjVFS* vfs) const {
    mj_deleteVFS(vfs);
    delete vfs;
  }
};

mjModel* LoadFromMemory(const GeneratedModel& generated) {
  mju_user_warning = PrintMujocoWarning;
  mju_user_error = ThrowMujocoError;
  std::unique_ptr<mjVFS, VfsDeleter> vfs(new mjVFS);
  mj_defaultVFS(vfs.get());
  auto add = [&](const std::string& name, const void* bytes, std::size_t size) {
    if (mj_makeEmptyFileVFS(vfs.get(), name.c_str(), static_cast<int>(size)) != 0) {
      throw std::runtime_error("MuJoCo VFS: cannot add '" + name + "'");
    }
    const int i = mj_findFileVFS(vfs.get(), name.c_str());
    std::memcpy(vfs->filedata[i], bytes, size);
  };
  add("world.xml", generated.xml.data(), generated.xml.size());
  for (const auto& [name, bytes] : generated.files) add(name, bytes.data(), bytes.size());
  char error[1000] = "";
  mjModel* model = mj_loadXML("world.xml", vfs.get(), error, sizeof(error));
  if (model == nullptr) {
    throw std::runtime_error(std::string("the generated MuJoCo model does not compile: ") + error);
  }
  return model;
}

}  // namespace

World::World(robot::RobotDescription robot, SceneDescription scene, WorldOptions options)
    : robot_(std::move(robot)),
      scene_(std::move(scene)),
      options_(std::move(options)),
      noise_rng_(options_.seed * 6364136223846793005ull + 1442695040888963407ull) {
  options_.Validate();
  robot_.Validate();
  // Camera slots: the global camera, then every mounted camera.
  std::vector<CameraSlot> slots;
  {
    CameraSlot g;
    g.name = scene_.global_camera.name;
    g.mount = robot::CameraMount::kEyeToHand;
    g.model = options_.cameras.ByName(scene_.global_camera.model);
    g.X_true = scene_.global_camera.X_RC;
    slots.push_back(g);
  }
  for (const robot::ArmDescription& arm : robot_.arms) {
    for (const robot::MountedCameraDescription& c : arm.cameras) {
      CameraSlot w;
      w.name = c.name;
      w.mount = robot::CameraMount::kEyeInHand;
      w.arm = arm.arm;
      w.model = options_.cameras.ByName(c.model);
      w.X_true = c.X_tcp_camera;
      slots.push_back(w);
    }
  }
  MjcfOptions mjcf = options_.mjcf;
  for (const CameraSlot& s : slots) {
    mjcf.cameras.push_back({s.name, s.model.width, s.model.height, s.model.fovy_deg});
  }
  mjcf.offscreen_samples = options_.render.msaa_samples;
  const GeneratedModel generated = GenerateWorldMjcf(robot_, scene_, mjcf);
  model_ = LoadFromMemory(generated);
  data_ = mj_makeData(model_);

  // Calibration errors: one fixed perturbation per camera, from a stream of its own.
  std::mt19937_64 calibration_rng(options_.seed ^ 0xC0FFEEull);
  for (CameraSlot& s : slots) {
    s.mj_camera_id = mj_name2id(model_, mjOBJ_CAMERA, s.name.c_str());
    if (s.mj_camera_id < 0) throw std::runtime_error("camera '" + s.name + "' not in the model");
    s.intrinsics = camera::Intrinsics::FromFovY(s.model.width, s.model.height,
                                                s.model.fovy_deg * M_PI / 180.0);
    s.X_calibrated = Perturb(s.X_true, s.mount == robot::CameraMount::kEyeToHand
                                           ? options_.global_calibration_error
                                           : options_.wrist_calibration_error,
                             calibration_rng);
  }
  cameras_ = std::move(slots);

  // Servo bookkeeping.
  for (const robot::ArmDescription& arm : robot_.arms) {
    ArmServo& s = servos_[robot::Index(arm.arm)];
    const std::string prefix = robot::ToString(arm.arm);
    for (int i = 0; i < kArmDof; ++i) {
      const std::string name = prefix + "/" + arm.joints[i].name;
      const int j = mj_name2id(model_, mjOBJ_JOINT, name.c_str());
      s.qpos_adr[i] = model_->jnt_qposadr[j];
      s.dof_adr[i] = model_->jnt_dofadr[j];
      s.actuator[i] = mj_name2id(model_, mjOBJ_ACTUATOR, name.c_str());
    }
    for (int f = 0; f < 2; ++f) {
      const std::string name = prefix + (f == 0 ? "/finger_a" : "/finger_b");
      s.finger_qpos_adr[f] = model_->jnt_qposadr[mj_name2id(model_, mjOBJ_JOINT, name.c_str())];
      s.finger_actuator[f] = mj_name2id(model_, mjOBJ_ACTUATOR, name.c_str());
    }
    s.lower = robot_.lower_limits(arm.arm);
    s.upper = robot_.upper_limits(arm.arm);
    s.max_velocity = robot_.max_velocity(arm.arm);
    s.tcp_site = mj_name2id(model_, mjOBJ_SITE, (prefix + "/tcp").c_str());
  }
  // Geom -> scene object (through the geom's root body).
  geom_to_object_.assign(model_->ngeom, -1);
  for (int g = 0; g < model_->ngeom; ++g) {
    const int root = model_->body_rootid[model_->geom_bodyid[g]];
    const char* root_name = mj_id2name(model_, mjOBJ_BODY, root);
    if (root_name == nullptr) continue;
    if (auto index = scene_.FindObject(root_name)) geom_to_object_[g] = static_cast<int>(*index);
  }
  for (const robot::ArmDescription& arm : robot_.arms) {
    ResetArm(arm.arm, arm.home_rad);
    ResetGripper(arm.arm, 2.0 * arm.gripper.finger_travel_m);
  }
  mj_forward(model_, data_);
  renderer_ = std::make_unique<Renderer>(model_, options_.render);
}

World::~World() {
  renderer_.reset();
  if (data_ != nullptr) mj_deleteData(data_);
  if (model_ != nullptr) mj_deleteModel(model_);
}

double World::time_s() const { return data_->time; }

void World::ComputeControls() {
  for (ArmServo& s : servos_) {
    const double alpha =
        std::clamp((data_->time - s.segment_start_s) / options_.control_period_s, 0.0, 1.0);
    const ArmJoints q = s.start + alpha * (s.goal - s.start);
    s.reference_velocity =
        alpha < 1.0 ? ArmJoints((s.goal - s.start) / options_.control_period_s) : ArmJoints::Zero();
    for (int i = 0; i < kArmDof; ++i) data_->ctrl[s.actuator[i]] = q[i];
  }
}

void World::Step() {
  ComputeControls();
  mj_step1(model_, data_);
  // Gravity and Coriolis compensation on the arm joints, as the real robot's controller does,
  // plus the damping feedforward kd qd*: the PD servo then only rejects tracking errors.
  for (const ArmServo& s : servos_) {
    for (int i = 0; i < kArmDof; ++i) {
      const int dof = s.dof_adr[i];
      data_->qfrc_applied[dof] =
          data_->qfrc_bias[dof] + model_->dof_damping[dof] * s.reference_velocity[i];
    }
  }
  mj_step2(model_, data_);
}

void World::Advance(double duration_s) {
  const int steps = static_cast<int>(std::lround(duration_s / model_->opt.timestep));
  for (int i = 0; i < steps; ++i) Step();
  mj_forward(model_, data_);  // Positions, cameras and contacts consistent with qpos.
  NotePhysicsWarnings();
}

void World::NotePhysicsWarnings() {
  if (!physics_problem_.empty()) return;  // The first one is the cause.
  for (int w = 0; w < mjNWARNING; ++w) {
    if (data_->warning[w].number == 0) continue;
    char at[64];
    std::snprintf(at, sizeof(at), "MuJoCo warning at t = %.3f s: ", data_->time);
    physics_problem_ = at + std::string(mju_warningText(w, data_->warning[w].lastinfo));
    if (w == mjWARN_CONTACTFULL) {
      physics_problem_ +=
          " (the scene's resting contacts exceed the contact buffer: fewer or "
          "simpler objects, or a larger world.mjcf contact capacity)";
    }
    return;
  }
}

void World::AdvanceControlPeriod() { Advance(options_.control_period_s); }

void World::SetArmTarget(Arm arm, const ArmJoints& q_target_rad) {
  ArmServo& s = servos_[robot::Index(arm)];
  if (!q_target_rad.allFinite()) {
    throw std::invalid_argument(std::string("joint target of the ") + robot::ToString(arm) +
                                " arm has a non-finite entry");
  }
  // Start from where the servo is now (the interpolated command), not from the measurement.
  const double alpha =
      std::clamp((data_->time - s.segment_start_s) / options_.control_period_s, 0.0, 1.0);
  s.start = s.start + alpha * (s.goal - s.start);
  const ArmJoints max_step = s.max_velocity * options_.control_period_s;
  s.goal = q_target_rad.cwiseMax(s.lower).cwiseMin(s.upper);
  s.goal = s.start + (s.goal - s.start).cwiseMax(-max_step).cwiseMin(max_step);
  s.segment_start_s = data_->time;
}

void World::SetGripperTarget(Arm arm, double opening_m, double max_force_n) {
  const ArmServo& s = servos_[robot::Index(arm)];
  const robot::GripperDescription& g = robot_.arm(arm).gripper;
  const double per_finger = std::clamp(0.5 * opening_m, 0.0, g.finger_travel_m);
  const double force = std::clamp(max_force_n, 0.0, g.finger_max_force_n);
  for (int f = 0; f < 2; ++f) {
    const int a = s.finger_actuator[f];
    data_->ctrl[a] = per_finger;
    // Force limit as the actuator's force range (the real gripper's force setting).
    model_->actuator_forcerange[2 * a] = -force;
    model_->actuator_forcerange[2 * a + 1] = force;
  }
}

robot::JointState World::joint_state() const {
  robot::JointState js;
  for (int a = 0; a < robot::kNumArms; ++a) {
    const ArmServo& s = servos_[a];
    for (int i = 0; i < kArmDof; ++i) {
      js.position_rad[a][i] = data_->qpos[s.qpos_adr[i]];
      js.velocity_rad_s[a][i] = data_->qvel[s.dof_adr[i]];
    }
    js.gripper_opening_m[a] = data_->qpos[s.finger_qpos_adr[0]] + data_->qpos[s.finger_qpos_adr[1]];
  }
  js.stamp_s = data_->time;
  return js;
}

void World::ResetArm(Arm arm, const ArmJoints& q_rad) {
  ArmServo& s = servos_[robot::Index(arm)];
  const ArmJoints q = q_rad.cwiseMax(s.lower).cwiseMin(s.upper);
  for (int i = 0; i < kArmDof; ++i) {
    data_->qpos[s.qpos_adr[i]] = q[i];
    data_->qvel[s.dof_adr[i]] = 0.0;
    data_->ctrl[s.actuator[i]] = q[i];
  }
  s.start = s.goal = q;
  s.reference_velocity.setZero();
  s.segment_start_s = data_->time;
  ForgetSolverWarmstart();
  mj_forward(model_, data_);
}

void World::ResetGripper(Arm arm, double opening_m) {
  const ArmServo& s = servos_[robot::Index(arm)];
  const double per_finger = std::clamp(0.5 * opening_m, 0.0, robot_.arm(arm).gripper.finger_travel_m);
  for (int f = 0; f < 2; ++f) {
    data_->qpos[s.finger_qpos_adr[f]] = per_finger;
    data_->ctrl[s.finger_actuator[f]] = per_finger;
  }
  mj_forward(model_, data_);
}

int World::CameraIndex(const std::string& name) const {
  for (int i = 0; i < num_cameras(); ++i) {
    if (cameras_[i].name == name) return i;
  }
  return -1;
}

const std::string& World::camera_name(int index) const { return cameras_.at(index).name; }
robot::CameraMount World::camera_mount(int index) const { return cameras_.at(index).mount; }
Arm World::camera_arm(int index) const { return cameras_.at(index).arm; }
camera::Intrinsics World::camera_intrinsics(int index) const {
  return cameras_.at(index).intrinsics;
}
const CameraModel& World::camera_model(int index) const { return cameras_.at(index).model; }
Pose World::calibrated_extrinsics(int index) const { return cameras_.at(index).X_calibrated; }
Pose World::TrueCameraExtrinsics(int index) const { return cameras_.at(index).X_true; }

Pose World::TrueCameraPoseInRobot(int index) const {
  const CameraSlot& c = cameras_.at(index);
  const int id = c.mj_camera_id;
  const Pose X_WCmj = PoseFromMujoco(data_->cam_xpos + 3 * id, data_->cam_xmat + 9 * id);
  // MuJoCo's camera frame looks along -z with y up; the optical frame flips y and z.
  const Pose X_WC(X_WCmj.rotation_matrix() * Eigen::Vector3d(1, -1, -1).asDiagonal(),
                  X_WCmj.translation());
  return robot_.X_WR.inverse() * X_WC;
}

Pose World::TcpPoseInRobot(Arm arm) const {
  const int site = servos_[robot::Index(arm)].tcp_site;
  return robot_.X_WR.inverse() *
         PoseFromMujoco(data_->site_xpos + 3 * site, data_->site_xmat + 9 * site);
}

int World::BodyId(const std::string& name) const {
  const int id = mj_name2id(model_, mjOBJ_BODY, name.c_str());
  if (id < 0) throw std::invalid_argument("no body named '" + name + "' in the world");
  return id;
}

Pose World::BodyPoseInRobot(const std::string& body_name) const {
  const int id = BodyId(body_name);
  return robot_.X_WR.inverse() * PoseFromMujoco(data_->xpos + 3 * id, data_->xmat + 9 * id);
}

Pose World::ObjectPose(const std::string& object_name) const {
  if (!scene_.FindObject(object_name)) {
    throw std::invalid_argument("no object named '" + object_name + "' in the scene");
  }
  return BodyPoseInRobot(object_name);
}

void World::SetObjectPose(const std::string& object_name, const Pose& X_RO) {
  const auto index = scene_.FindObject(object_name);
  if (!index || !scene_.objects[*index].object.free) {
    throw std::invalid_argument("'" + object_name + "' is not a free object of the scene");
  }
  const int joint = mj_name2id(model_, mjOBJ_JOINT, (object_name + "/free").c_str());
  const int qadr = model_->jnt_qposadr[joint];
  const int vadr = model_->jnt_dofadr[joint];
  const Pose X_WO = robot_.X_WR * X_RO;
  for (int i = 0; i < 3; ++i) data_->qpos[qadr + i] = X_WO.translation()[i];
  QuatToMujoco(X_WO.rotation(), data_->qpos + qadr + 3);
  for (int i = 0; i < 6; ++i) data_->qvel[vadr + i] = 0.0;
  ForgetSolverWarmstart();
  mj_forward(model_, data_);
}

void World::ForgetSolverWarmstart() {
  // The constraint solver starts from the previous step's accelerations. After a teleport they
  // belong to other contacts; with elliptic cones and impratio 10 that stale start can leave a
  // resting object with metres per second of velocity after one step (seen: a box teleported
  // to its own pose flew off the table). Start the next solve from scratch.
  mju_zero(data_->qacc_warmstart, model_->nv);
}

cv::Mat World::RenderOverview(int width, int height) {
  RenderRequest request;
  request.camera_id = mj_name2id(model_, mjOBJ_CAMERA, "overview");
  request.width = std::min(width, renderer_->max_width());
  request.height = std::min(height, renderer_->max_height());
  request.depth = false;
  request.segmentation = false;
  return renderer_->Render(data_, request).rgb;
}

Capture World::CaptureCamera(int index, bool with_labels) {
  const CameraSlot& c = cameras_.at(index);
  RenderRequest request;
  request.camera_id = c.mj_camera_id;
  request.width = c.model.width;
  request.height = c.model.height;
  request.segmentation = with_labels;
  RenderedImages images = renderer_->Render(data_, request);
  Capture out;
  out.frame.rgb = images.rgb;
  out.frame.depth_m = images.depth_m;
  out.frame.intrinsics = c.intrinsics;
  out.frame.stamp_s = data_->time;
  if (options_.sensor_noise) {
    camera::ApplyDepthNoise(out.frame.depth_m, c.intrinsics, c.model.depth_noise, noise_rng_);
    camera::ApplyRgbNoise(out.frame.rgb, c.model.rgb_noise, noise_rng_);
  }
  if (with_labels) {
    out.object_ids = cv::Mat(images.segmentation.size(), CV_32SC1, cv::Scalar(-1));
    out.task_mask = cv::Mat::zeros(images.segmentation.size(), CV_8UC1);
    for (int v = 0; v < images.segmentation.rows; ++v) {
      const int* seg = images.segmentation.ptr<int>(v);
      int* ids = out.object_ids.ptr<int>(v);
      unsigned char* mask = out.task_mask.ptr<unsigned char>(v);
      for (int u = 0; u < images.segmentation.cols; ++u) {
        if (seg[u] < 0) continue;
        const int object = geom_to_object_[seg[u]];
        ids[u] = object;
        if (object >= 0 && scene_.objects[object].task_object) mask[u] = 255;
      }
    }
  }
  return out;
}

}  // namespace odil::sim
