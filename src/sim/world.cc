#include "odil/sim/world.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <set>
#include <stdexcept>

#include "odil/config/yaml_node.h"
#include "odil/geometry/so3.h"
#include "odil/sim/light_colour.h"
#include "odil/sim/mujoco_conversions.h"
#include "opencv2/imgproc.hpp"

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
  reality.Validate();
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
    throw std::runtime_error(CompileErrorMessage(generated, error));
  }
  return model;
}

}  // namespace

World::World(robot::RobotDescription robot, SceneDescription scene, WorldOptions options)
    : robot_(std::move(robot)),
      scene_(std::move(scene)),
      options_(std::move(options)),
      noise_rng_(options_.seed * 6364136223846793005ull + 1442695040888963407ull),
      reading_rng_(options_.seed ^ 0x5EAD1165ull) {
  options_.Validate();
  robot_.Validate();
  if (options_.plain_task_objects) {
    std::set<std::string> task_kinds;
    for (const ObjectInstance& o : scene_.objects) {
      if (o.task_object) task_kinds.insert(o.object.type_name);
    }
    for (ObjectInstance& o : scene_.objects) {
      if (o.task_object || task_kinds.count(o.object.type_name) > 0) o.plain = true;
      // A look-alike whose plain colour is given (not drawn from its seed) would be the task
      // object's identical twin: it is recoloured (ObjectInstance::recoloured).
      if (!o.task_object && task_kinds.count(o.object.type_name) > 0 &&
          LooksTheSameWhateverTheSeed(o)) {
        o.recoloured = true;
      }
    }
  }
  // Lights of different colours (a 4dof+ / 6dof+ placement drew them), white-balanced.
  if (options_.reality.lighting.light_colour) TintLights(options_.reality.lighting, &scene_.lights);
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
  mjcf.arm_collisions = options_.reality.hands.arm_collisions;
  // The textures and MuJoCo's compiler take a second or more each on a large scene: a stop is
  // honoured between them (and between the materials). The destructor does not run for a
  // constructor that throws, so the compiled model is freed here.
  const auto asked_to_stop = [this] { return options_.stop != nullptr && options_.stop->load(); };
  {
    const GeneratedModel generated = GenerateWorldMjcf(robot_, scene_, mjcf, options_.stop);
    if (asked_to_stop()) throw WorldBuildInterrupted();
    model_ = LoadFromMemory(generated);
  }  // The textures' bytes are MuJoCo's now.
  if (asked_to_stop()) {
    mj_deleteModel(model_);
    model_ = nullptr;
    throw WorldBuildInterrupted();
  }
  data_ = mj_makeData(model_);
  scratch_ = mj_makeData(model_);

  // Calibration errors: one fixed perturbation per camera, from a stream of its own.
  std::mt19937_64 calibration_rng(options_.seed ^ 0xC0FFEEull);
  for (CameraSlot& s : slots) {
    s.mj_camera_id = mj_name2id(model_, mjOBJ_CAMERA, s.name.c_str());
    if (s.mj_camera_id < 0) throw std::runtime_error("camera '" + s.name + "' not in the model");
    s.true_intrinsics = camera::Intrinsics::FromFovY(s.model.width, s.model.height,
                                                     s.model.fovy_deg * M_PI / 180.0);
    s.intrinsics = s.true_intrinsics;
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
  DrawLabErrors();
  // Geom -> arm (by name: "left/...", "right/..."), for contacts between the arms.
  geom_arm_.assign(model_->ngeom, -1);
  for (int g = 0; g < model_->ngeom; ++g) {
    const char* name = mj_id2name(model_, mjOBJ_GEOM, g);
    if (name == nullptr) continue;
    const std::string n = name;
    if (n.rfind("left/", 0) == 0) geom_arm_[g] = robot::Index(Arm::kLeft);
    if (n.rfind("right/", 0) == 0) geom_arm_[g] = robot::Index(Arm::kRight);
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

void World::DrawLabErrors() {
  const RealityOptions& reality = options_.reality;
  // Three streams of the lab's seed, so that switching one effect off leaves the others' draws
  // (and the same robot_seed means the same robot and cameras in the demo and every trial).
  std::mt19937_64 robot_rng(reality.robot_seed * 0x9E3779B97F4A7C15ull + 0x0B0Full);
  std::mt19937_64 camera_rng(reality.robot_seed * 0x9E3779B97F4A7C15ull + 0xCA3Eull);
  std::mt19937_64 session_rng(options_.seed * 0x9E3779B97F4A7C15ull + 0xE4905ull);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::uniform_real_distribution<double> symmetric(-1.0, 1.0);
  const RobotRealism& r = reality.robot;
  for (const robot::ArmDescription& arm : robot_.arms) {
    ArmServo& s = servos_[robot::Index(arm.arm)];
    for (int i = 0; i < kArmDof; ++i) {
      const double offset = r.joint_offset_sigma_rad * unit(robot_rng);
      Eigen::Vector3d link_error;
      for (int k = 0; k < 3; ++k) link_error[k] = r.link_offset_sigma_m * unit(robot_rng);
      if (!r.kinematic_errors) continue;
      s.offset[i] = offset;
      // The joint's body origin in its parent: the link before it is this much longer/bent.
      const int body = model_->jnt_bodyid[mj_name2id(
          model_, mjOBJ_JOINT,
          (std::string(robot::ToString(arm.arm)) + "/" + arm.joints[i].name).c_str())];
      for (int k = 0; k < 3; ++k) model_->body_pos[3 * body + k] += link_error[k];
    }
  }
  const CameraRealism& c = reality.cameras;
  for (CameraSlot& slot : cameras_) {
    const double focal = 1.0 + c.focal_error_sigma * unit(camera_rng);
    const double dcx = c.principal_point_sigma_px * unit(camera_rng);
    const double dcy = c.principal_point_sigma_px * unit(camera_rng);
    if (c.intrinsics_error) {
      slot.intrinsics.fx *= focal;
      slot.intrinsics.fy *= focal;
      slot.intrinsics.cx += dcx;
      slot.intrinsics.cy += dcy;
    }
    const double gain = 1.0 + c.exposure_gain_range * symmetric(session_rng);
    const double red = 1.0 + c.white_balance_range * symmetric(session_rng);
    const double blue = 1.0 + c.white_balance_range * symmetric(session_rng);
    if (c.exposure_variation) slot.channel_gain = gain * Eigen::Vector3d(red, 1.0, blue);
    const TimingRealism& t = reality.timing;
    if (t.frame_age) {
      slot.age_s =
          slot.mount == robot::CameraMount::kEyeToHand ? t.global_frame_age_s : t.wrist_frame_age_s;
    }
    history_span_s_ = std::max(history_span_s_, slot.age_s + (t.motion_blur ? t.exposure_s : 0.0));
  }
}

std::string World::LabDescription() const {
  const RealityOptions& r = options_.reality;
  char text[256];
  std::snprintf(text, sizeof(text), "robot_seed %llu",
                static_cast<unsigned long long>(r.robot_seed));
  std::string out = text;
  if (r.robot.kinematic_errors) {
    std::snprintf(text, sizeof(text), "; kinematic errors %.9g rad, %.9g m",
                  r.robot.joint_offset_sigma_rad, r.robot.link_offset_sigma_m);
    out += text;
  }
  if (r.cameras.intrinsics_error) {
    std::snprintf(text, sizeof(text), "; intrinsics error %.9g, %.9g px",
                  r.cameras.focal_error_sigma, r.cameras.principal_point_sigma_px);
    out += text;
  }
  // Not the robot, but what the demo's images show: a trial must see the same kind of object.
  if (options_.plain_task_objects) out += "; plain task objects";
  return out;
}

World::~World() {
  renderer_.reset();
  if (scratch_ != nullptr) mj_deleteData(scratch_);
  if (data_ != nullptr) mj_deleteData(data_);
  if (model_ != nullptr) mj_deleteModel(model_);
}

double World::time_s() const { return data_->time; }

void World::ComputeControls() {
  ApplyDueCommands();
  const RobotRealism& r = options_.reality.robot;
  const double dt_s = model_->opt.timestep;
  for (ArmServo& s : servos_) {
    const double alpha =
        std::clamp((data_->time - s.segment_start_s) / options_.control_period_s, 0.0, 1.0);
    const ArmJoints q = s.start + alpha * (s.goal - s.start);
    if (r.controller_dynamics && r.lag_time_constant_s > 0.0) {
      // First-order low-pass of the interpolated reference, discretised exactly per step.
      const double keep = std::exp(-dt_s / r.lag_time_constant_s);
      const ArmJoints next = keep * s.filtered + (1.0 - keep) * q;
      s.reference_velocity = (next - s.filtered) / dt_s;
      s.filtered = next;
    } else {
      s.reference_velocity = alpha < 1.0 ? ArmJoints((s.goal - s.start) / options_.control_period_s)
                                         : ArmJoints::Zero();
      s.filtered = q;
    }
    for (int i = 0; i < kArmDof; ++i) data_->ctrl[s.actuator[i]] = s.filtered[i];
  }
}

void World::ApplyDueCommands() {
  for (ArmServo& s : servos_) {
    while (!s.pending.empty() && s.pending.front().first <= data_->time + 1e-9) {
      StartSegment(s, s.pending.front().second, s.pending.front().first);
      s.pending.pop_front();
    }
  }
}

void World::StartSegment(ArmServo& s, const ArmJoints& goal_true_rad, double t_s) {
  // Start from where the reference is now (the interpolated command), not from the measurement.
  const double alpha = std::clamp((t_s - s.segment_start_s) / options_.control_period_s, 0.0, 1.0);
  s.start = s.start + alpha * (s.goal - s.start);
  const ArmJoints max_step = s.max_velocity * options_.control_period_s;
  s.goal = s.start + (goal_true_rad - s.start).cwiseMax(-max_step).cwiseMin(max_step);
  s.segment_start_s = t_s;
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
  if (options_.reality.hands.arm_collisions) NoteArmCollision();
  RememberState();
}

void World::RememberState() {
  if (history_span_s_ <= 0.0) return;
  Snapshot snapshot;
  if (history_.size() > 1 && history_[1].t_s < data_->time - history_span_s_ - 1e-9) {
    snapshot = std::move(history_.front());  // Reuse the oldest entry's storage.
    history_.pop_front();
  }
  snapshot.t_s = data_->time;
  snapshot.qpos.assign(data_->qpos, data_->qpos + model_->nq);
  history_.push_back(std::move(snapshot));
}

void World::PoseScratchAt(double t_s) const {
  const double* qpos = data_->qpos;
  double time_s = data_->time;
  // The latest remembered state not after t_s; the oldest if the history does not reach back
  // that far (just after set-up, whose teleports clear it).
  for (auto it = history_.rbegin(); it != history_.rend(); ++it) {
    qpos = it->qpos.data();
    time_s = it->t_s;
    if (it->t_s <= t_s + 1e-9) break;
  }
  if (t_s >= data_->time) {
    qpos = data_->qpos;
    time_s = data_->time;
  }
  mju_copy(scratch_->qpos, qpos, model_->nq);
  scratch_->time = time_s;
  mj_kinematics(model_, scratch_);
  mj_comPos(model_, scratch_);
  mj_camlight(model_, scratch_);
}

void World::Advance(double duration_s) {
  const int steps = static_cast<int>(std::lround(duration_s / model_->opt.timestep));
  for (int i = 0; i < steps; ++i) Step();
  mj_forward(model_, data_);  // Positions, cameras and contacts consistent with qpos.
  NotePhysicsWarnings();
}

void World::NoteArmCollision() {
  if (!arm_collision_.empty()) return;  // The first one is the cause.
  for (int c = 0; c < data_->ncon; ++c) {
    const mjContact& contact = data_->contact[c];
    const int a = geom_arm_[contact.geom1], b = geom_arm_[contact.geom2];
    if (a < 0 || b < 0 || a == b) continue;
    char text[256];
    std::snprintf(text, sizeof(text), "the arms collided at t = %.3f s: %s and %s", data_->time,
                  mj_id2name(model_, mjOBJ_GEOM, contact.geom1),
                  mj_id2name(model_, mjOBJ_GEOM, contact.geom2));
    arm_collision_ = text;
    return;
  }
}

std::vector<World::ArmContact> World::ArmContacts(Arm arm, const std::vector<std::string>& carried,
                                                  double min_depth_m) const {
  std::vector<int> carried_index;
  for (const std::string& name : carried) {
    const auto index = scene_.FindObject(name);
    if (!index) throw std::invalid_argument("ArmContacts: '" + name + "' is not a scene object");
    carried_index.push_back(static_cast<int>(*index));
  }
  // A geom of the arm, or of an object it carries.
  auto ours = [&](int g) {
    if (geom_arm_[g] == robot::Index(arm)) return true;
    return std::find(carried_index.begin(), carried_index.end(), geom_to_object_[g]) !=
           carried_index.end();
  };
  auto label = [&](int g) {
    const char* name = mj_id2name(model_, mjOBJ_GEOM, g);
    if (name != nullptr) return std::string(name);
    const char* body = mj_id2name(model_, mjOBJ_BODY, model_->geom_bodyid[g]);
    return std::string(body != nullptr ? body : "world") + " (geom " + std::to_string(g) + ")";
  };
  std::vector<ArmContact> contacts;
  for (int c = 0; c < data_->ncon; ++c) {
    const mjContact& contact = data_->contact[c];
    if (-contact.dist <= min_depth_m) continue;
    int mine = contact.geom1, other = contact.geom2;
    if (!ours(mine)) std::swap(mine, other);
    if (!ours(mine) || ours(other)) continue;  // Neither is ours, or an arm and its own load.
    const int object = geom_to_object_[other];
    contacts.push_back({label(mine), label(other),
                        object >= 0 ? scene_.objects[static_cast<std::size_t>(object)].name : "",
                        -contact.dist});
  }
  std::sort(contacts.begin(), contacts.end(),
            [](const ArmContact& a, const ArmContact& b) { return a.depth_m > b.depth_m; });
  return contacts;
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
          " (the scene's contacts exceed the contact buffer: fewer or simpler objects, or a "
          "larger world.mjcf.nconmax and njmax)";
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
  // Limits hold for the readings (the controller's joint space); the servo runs on true angles.
  const ArmJoints goal_true =
      ArmJoints(q_target_rad.cwiseMax(s.lower).cwiseMin(s.upper)) - s.offset;
  const RobotRealism& r = options_.reality.robot;
  if (r.controller_dynamics && r.command_dead_time_s > 0.0) {
    s.pending.emplace_back(data_->time + r.command_dead_time_s, goal_true);
  } else {
    StartSegment(s, goal_true, data_->time);
  }
}

double World::gripper_target_opening_m(Arm arm) const {
  const ArmServo& s = servos_[robot::Index(arm)];
  return data_->ctrl[s.finger_actuator[0]] + data_->ctrl[s.finger_actuator[1]];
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

robot::JointState World::joint_state() {
  // One sample per instant: the encoders are read at a rate, and two reads at the same time
  // get the same sample (so a recording's one state per period is what the controller saw).
  if (last_reading_ && last_reading_->stamp_s == data_->time) return *last_reading_;
  const RobotRealism& r = options_.reality.robot;
  std::normal_distribution<double> read_noise(0.0, r.reading_noise_sigma_rad);
  robot::JointState js;
  for (int a = 0; a < robot::kNumArms; ++a) {
    const ArmServo& s = servos_[a];
    for (int i = 0; i < kArmDof; ++i) {
      double q = data_->qpos[s.qpos_adr[i]] + s.offset[i];
      if (r.reading_errors) {
        if (r.reading_noise_sigma_rad > 0.0) q += read_noise(reading_rng_);
        if (r.encoder_resolution_rad > 0.0) {
          q = r.encoder_resolution_rad * std::round(q / r.encoder_resolution_rad);
        }
      }
      js.position_rad[a][i] = q;
      js.velocity_rad_s[a][i] = data_->qvel[s.dof_adr[i]];
    }
    js.gripper_opening_m[a] = data_->qpos[s.finger_qpos_adr[0]] + data_->qpos[s.finger_qpos_adr[1]];
  }
  js.stamp_s = data_->time;
  last_reading_ = js;
  return js;
}

void World::ResetArm(Arm arm, const ArmJoints& q_rad) {
  ArmServo& s = servos_[robot::Index(arm)];
  const ArmJoints q = ArmJoints(q_rad.cwiseMax(s.lower).cwiseMin(s.upper)) - s.offset;
  for (int i = 0; i < kArmDof; ++i) {
    data_->qpos[s.qpos_adr[i]] = q[i];
    data_->qvel[s.dof_adr[i]] = 0.0;
    data_->ctrl[s.actuator[i]] = q[i];
  }
  s.start = s.goal = s.filtered = q;
  s.reference_velocity.setZero();
  s.pending.clear();
  s.segment_start_s = data_->time;
  ForgetSolverWarmstart();
  ForgetHistory();
  mj_forward(model_, data_);
}

void World::ResetGripper(Arm arm, double opening_m) {
  const ArmServo& s = servos_[robot::Index(arm)];
  const double per_finger = std::clamp(0.5 * opening_m, 0.0, robot_.arm(arm).gripper.finger_travel_m);
  for (int f = 0; f < 2; ++f) {
    data_->qpos[s.finger_qpos_adr[f]] = per_finger;
    data_->ctrl[s.finger_actuator[f]] = per_finger;
  }
  ForgetHistory();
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
camera::Intrinsics World::true_camera_intrinsics(int index) const {
  return cameras_.at(index).true_intrinsics;
}
const CameraModel& World::camera_model(int index) const { return cameras_.at(index).model; }
Pose World::calibrated_extrinsics(int index) const { return cameras_.at(index).X_calibrated; }
Pose World::TrueCameraExtrinsics(int index) const { return cameras_.at(index).X_true; }

namespace {
// The optical frame (OpenCV convention) of MuJoCo camera `id` in W, as `data` has it.
Pose OpticalPoseInWorld(const mjData* data, int id) {
  const Pose X_WCmj = PoseFromMujoco(data->cam_xpos + 3 * id, data->cam_xmat + 9 * id);
  // MuJoCo's camera frame looks along -z with y up; the optical frame flips y and z.
  return Pose(X_WCmj.rotation_matrix() * Eigen::Vector3d(1, -1, -1).asDiagonal(),
              X_WCmj.translation());
}

// Linear motion blur of `rgb` along `shift_px` (the image motion during the exposure, assumed
// uniform over the image: the motion at the principal point). Below half a pixel: unchanged.
void ApplyMotionBlur(cv::Mat& rgb, const Eigen::Vector2d& shift_px) {
  const double length = shift_px.norm();
  if (!(length >= 0.5)) return;
  const int size = 2 * static_cast<int>(std::ceil(0.5 * length)) + 1;
  cv::Mat kernel = cv::Mat::zeros(size, size, CV_32FC1);
  const int samples = 4 * size;
  const double c = 0.5 * (size - 1);
  for (int k = 0; k < samples; ++k) {  // The segment, sampled and splatted bilinearly.
    const double s = static_cast<double>(k) / (samples - 1) - 0.5;
    const double x = c + s * shift_px.x(), y = c + s * shift_px.y();
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const double fx = x - x0, fy = y - y0;
    for (int dy = 0; dy <= 1; ++dy) {
      for (int dx = 0; dx <= 1; ++dx) {
        const int xi = std::clamp(x0 + dx, 0, size - 1), yi = std::clamp(y0 + dy, 0, size - 1);
        kernel.at<float>(yi, xi) += static_cast<float>((dx ? fx : 1 - fx) * (dy ? fy : 1 - fy));
      }
    }
  }
  kernel /= cv::sum(kernel)[0];
  cv::filter2D(rgb, rgb, -1, kernel, cv::Point(-1, -1), 0.0, cv::BORDER_REPLICATE);
}

// Median of the valid (> 0) depths (m), sampled on a coarse grid; 0.5 m if there is none.
double TypicalDepth(const cv::Mat& depth_m) {
  std::vector<float> values;
  for (int v = 0; v < depth_m.rows; v += 8) {
    for (int u = 0; u < depth_m.cols; u += 8) {
      const float z = depth_m.at<float>(v, u);
      if (z > 0.0f) values.push_back(z);
    }
  }
  if (values.empty()) return 0.5;
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}
}  // namespace

Pose World::TrueCameraPoseInRobot(int index) const {
  return robot_.X_WR.inverse() * OpticalPoseInWorld(data_, cameras_.at(index).mj_camera_id);
}

Pose World::TrueTcpPoseAtReading(Arm arm, const ArmJoints& q_reading_rad) const {
  const ArmServo& s = servos_[robot::Index(arm)];
  mju_copy(scratch_->qpos, data_->qpos, model_->nq);
  for (int i = 0; i < kArmDof; ++i) scratch_->qpos[s.qpos_adr[i]] = q_reading_rad[i] - s.offset[i];
  mj_kinematics(model_, scratch_);
  return robot_.X_WR.inverse() *
         PoseFromMujoco(scratch_->site_xpos + 3 * s.tcp_site, scratch_->site_xmat + 9 * s.tcp_site);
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
  ForgetHistory();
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
  // The frame shows the world as it was `age` ago (reality.timing), exposed over the
  // exposure_s before that.
  const TimingRealism& timing = options_.reality.timing;
  const double shown_s = data_->time - c.age_s;
  const bool past = history_span_s_ > 0.0;
  Pose X_WC_exposure_start;
  if (past && timing.motion_blur) {
    PoseScratchAt(shown_s - timing.exposure_s);
    X_WC_exposure_start = OpticalPoseInWorld(scratch_, c.mj_camera_id);
  }
  if (past) PoseScratchAt(shown_s);
  const mjData* shown = past ? scratch_ : data_;
  RenderedImages images = renderer_->Render(shown, request);
  Capture out;
  out.frame.rgb = images.rgb;
  out.frame.depth_m = images.depth_m;
  out.frame.intrinsics = c.intrinsics;
  out.frame.stamp_s = shown->time;
  if (past && timing.motion_blur) {
    // Image motion of the scene point on the optical axis at the typical depth.
    const Pose X_C1_C0 =
        OpticalPoseInWorld(scratch_, c.mj_camera_id).inverse() * X_WC_exposure_start;
    const Eigen::Vector3d p1(0.0, 0.0, TypicalDepth(images.depth_m));
    const Eigen::Vector3d p0 = X_C1_C0.inverse() * p1;
    if (p0.z() > 1e-3) {
      const camera::Intrinsics& K = c.true_intrinsics;
      const Eigen::Vector2d shift(-K.fx * p0.x() / p0.z(), -K.fy * p0.y() / p0.z());
      ApplyMotionBlur(out.frame.rgb, shift);
    }
  }
  if (c.channel_gain != Eigen::Vector3d::Ones()) {
    // Auto-exposure and white balance (reality.cameras): RGB order.
    cv::multiply(out.frame.rgb,
                 cv::Scalar(c.channel_gain.x(), c.channel_gain.y(), c.channel_gain.z()),
                 out.frame.rgb);
  }
  if (options_.sensor_noise) {
    camera::ApplyDepthNoise(out.frame.depth_m, c.true_intrinsics, c.model.depth_noise, noise_rng_);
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
