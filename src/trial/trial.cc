#include "odil/trial/trial.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <stdexcept>

#include "odil/config/yaml_node.h"
#include "odil/kinematics/arm_model.h"
#include "odil/perception/random_seed.h"
#include "odil/playback/recording.h"
#include "odil/robot/description.h"
#include "odil/servo/dinobot_servo.h"
#include "odil/servo/global_open_loop_servo.h"
#include "odil/servo/robotap_servo.h"
#include "odil/sim/sim_robot.h"
#include "odil/tasks/demonstrator.h"
#include "odil/trial/trial_config.h"

namespace odil::trial {
namespace {

using geometry::Pose;
constexpr int kGlobalCamera = 0;  // sim::World's camera order (docs/scenes.md).
constexpr int kWristCamera = 1;

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// Linear interpolation of one arm's joints (and gripper command) of `trajectory` at t_s,
/// clamped to its ends.
struct Sample {
  robot::ArmJoints q;
  double opening_m = 0.0;
  double force_n = 0.0;
};
Sample At(const coordination::JointTrajectory& trajectory, robot::Arm arm, double t_s) {
  const int a = robot::Index(arm);
  const std::vector<double>& t = trajectory.t_s;
  if (t_s <= t.front()) {
    return {trajectory.q_rad[a].front(), trajectory.gripper_opening_m[a].front(),
            trajectory.gripper_force_n[a].front()};
  }
  if (t_s >= t.back()) {
    return {trajectory.q_rad[a].back(), trajectory.gripper_opening_m[a].back(),
            trajectory.gripper_force_n[a].back()};
  }
  const std::size_t i =
      static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), t_s) - t.begin()) - 1;
  const double s = (t_s - t[i]) / (t[i + 1] - t[i]);
  // Gripper commands are steps (a command holds until the next sample), joints interpolate.
  return {trajectory.q_rad[a][i] + s * (trajectory.q_rad[a][i + 1] - trajectory.q_rad[a][i]),
          trajectory.gripper_opening_m[a][i], trajectory.gripper_force_n[a][i]};
}

/// Plays the adapted trajectory through the robot interface at its control period: at each
/// tick the joint target is the trajectory one period ahead (the robot interpolates towards it
/// over the period), the gripper command the current one.
double Execute(robot::Robot& robot, const coordination::JointTrajectory& trajectory,
               const std::atomic<bool>* stop,
               const std::function<void(const TrialStatus&)>& on_status,
               const std::function<void(double t_s)>& on_period) {
  const double period_s = robot.control_period_s();
  const double t0_s = robot.ReadJointState().stamp_s;
  double t_s = 0.0;
  std::array<double, robot::kNumArms> last_opening{-1.0, -1.0};
  std::array<double, robot::kNumArms> last_force{-1.0, -1.0};
  while (t_s < trajectory.duration_s() + period_s) {
    if (stop != nullptr && stop->load()) {
      robot.Stop();
      break;
    }
    for (robot::Arm arm : {robot::Arm::kLeft, robot::Arm::kRight}) {
      const int a = robot::Index(arm);
      robot.CommandJointTargets(arm, At(trajectory, arm, t_s + period_s).q);
      const Sample now = At(trajectory, arm, t_s);
      if (now.opening_m != last_opening[a] || now.force_n != last_force[a]) {
        robot.CommandGripper(arm, now.opening_m, now.force_n);
        last_opening[a] = now.opening_m;
        last_force[a] = now.force_n;
      }
    }
    robot.WaitForNextPeriod();
    t_s += period_s;
    if (on_period) on_period(t_s);
    if (on_status) {
      TrialStatus status;
      status.phase = TrialStatus::Phase::kExecute;
      status.t_s = std::min(t_s, trajectory.duration_s());
      status.bound_s = trajectory.duration_s();
      on_status(status);
    }
  }
  return robot.ReadJointState().stamp_s - t0_s;
}

nlohmann::json PoseJson(const Pose& X) {
  const Eigen::Quaterniond& q = X.rotation();
  return {{"xyz", {X.translation().x(), X.translation().y(), X.translation().z()}},
          {"quat_xyzw", {q.x(), q.y(), q.z(), q.w()}}};
}

/// The recording's manifest (what was run, how the servo ended) and the configuration that
/// `odil playback` rebuilds the controller from.
void FinishRecording(playback::Recorder& recorder, const tasks::TaskSpec& task,
                     const TrialOptions& options, const servo::ServoRunResult& servo) {
  const nlohmann::json source = {{"task", task.name},
                                 {"method", ToString(options.method)},
                                 {"condition", tasks::ToString(options.condition)},
                                 {"seed", options.seed},
                                 {"demo", options.record_demo_path},
                                 {"config", "config.yaml"}};
  nlohmann::json outcome = {{"converged", servo.converged},
                            {"failure_reason", servo.failure_reason},
                            {"steps", servo.steps.size()},
                            {"duration_s", servo.duration_s}};
  if (servo.X_RBt) outcome["X_RBt"] = PoseJson(*servo.X_RBt);
  const std::filesystem::path config = recorder.dir() / "config.yaml";
  std::ofstream out(config);
  out << DumpTrialConfig(options);
  out.close();
  if (!out) throw config::ConfigError(config.string() + ": could not write");
  recorder.Finish(source, outcome);
}

/// "848x480, fx 447.28 fy 447.28 cx 423.5 cy 239.5" (px), for the mismatch message.
std::string Describe(const camera::Intrinsics& K) {
  char text[160];
  std::snprintf(text, sizeof(text), "%dx%d, fx %.9g fy %.9g cx %.9g cy %.9g", K.width, K.height,
                K.fx, K.fy, K.cx, K.cy);
  return text;
}

}  // namespace

void CheckCamerasMatchDemo(const demo::Demonstration& demo, const sim::World& world) {
  auto check = [&](const char* which, const demo::BottleneckView& view, int index) {
    const camera::Intrinsics& recorded = view.frame.intrinsics;
    const camera::Intrinsics run = world.camera_intrinsics(index);
    const auto near = [](double a, double b) { return std::abs(a - b) <= kIntrinsicsTolerancePx; };
    if (recorded.width == run.width && recorded.height == run.height && near(recorded.fx, run.fx) &&
        near(recorded.fy, run.fy) && near(recorded.cx, run.cx) && near(recorded.cy, run.cy)) {
      return;
    }
    const std::string key = "world.cameras." + world.camera_model(index).name;
    throw std::invalid_argument(
        std::string("the ") + which + " camera '" + world.camera_name(index) + "' (" + key +
        ") takes " + Describe(run) + " images but the demonstration's " + which + " view '" +
        view.camera + "' is " + Describe(recorded) + "; the servo compares the two, so set " + key +
        ".width, height and fovy_deg to the demo's (its config.yaml) or record a new demo");
  };
  check("global", demo.global, kGlobalCamera);
  check("wrist", demo.wrist, kWristCamera);
}

const char* ToString(Method method) {
  switch (method) {
    case Method::kOdil: return "odil";
    case Method::kFgrIcp: return "fgr_icp";
    case Method::kDinoBot: return "dinobot";
    case Method::kRoboTap: return "robotap";
  }
  return "?";
}

Method MethodFromString(const std::string& name) {
  for (Method m : {Method::kOdil, Method::kFgrIcp, Method::kDinoBot, Method::kRoboTap}) {
    if (name == ToString(m)) return m;
  }
  throw std::invalid_argument("unknown method '" + name +
                              "' (expected odil, fgr_icp, dinobot or robotap)");
}

servo::BottleneckViews ViewsFromDemo(const demo::Demonstration& demo) {
  servo::BottleneckViews views;
  views.servo_arm = demo.servo_arm;
  views.X_RB = demo.X_RB;
  views.global_frame = demo.global.frame;
  views.global_mask = demo.global.mask;
  views.X_RCg = demo.global.X_extrinsics;
  views.wrist_frame = demo.wrist.frame;
  views.wrist_mask = demo.wrist.mask;
  views.X_ECw = demo.wrist.X_extrinsics;
  return views;
}

Pose BaselineStartPose(const Pose& X_RBt_true, const TrialOptions& options, std::uint64_t seed) {
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 0xBA5E11ull);
  std::uniform_real_distribution<double> symmetric(-1.0, 1.0), unit(0.0, 1.0);
  const Eigen::Vector3d offset(options.baseline_start_xy_m * symmetric(rng),
                               options.baseline_start_xy_m * symmetric(rng),
                               options.baseline_start_height_m);
  const double tilt_axis_rad = M_PI * symmetric(rng);
  const double tilt_rad = options.baseline_start_tilt_rad * unit(rng);
  const double yaw_rad = options.baseline_start_yaw_rad * symmetric(rng);
  const Eigen::Matrix3d R_tilt =
      Eigen::AngleAxisd(tilt_rad,
                        Eigen::Vector3d(std::cos(tilt_axis_rad), std::sin(tilt_axis_rad), 0.0))
          .toRotationMatrix();
  const Eigen::Matrix3d R_yaw =
      Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  // Turned about the TCP's own position: a person tilts and turns the hand where it is.
  return Pose(Eigen::Quaterniond(R_yaw * R_tilt * X_RBt_true.rotation_matrix()),
              X_RBt_true.translation() + offset);
}

double ServoTimeout(const TrialOptions& options) {
  switch (options.method) {
    case Method::kOdil:
      return options.servo.timeout_s;
    case Method::kFgrIcp:
      return options.fgr_icp.timeout_s;
    case Method::kDinoBot:
      return options.dinobot.timeout_s;
    case Method::kRoboTap:
      return options.robotap.timeout_s;
  }
  return options.servo.timeout_s;
}

std::unique_ptr<servo::VisualServo> MakeServo(const servo::BottleneckViews& views,
                                              const kinematics::ArmModel& model,
                                              const TrialOptions& options) {
  servo::ThreeStageServoOptions servo_options = options.servo;
  servo_options.six_dof = options.condition == tasks::Condition::k6DofPlus;
  switch (options.method) {
    case Method::kOdil:
      return std::make_unique<servo::ThreeStageServo>(views, model, servo_options);
    case Method::kFgrIcp: {
      servo::GlobalOpenLoopServoOptions o = options.fgr_icp;
      o.six_dof = servo_options.six_dof;
      o.control_period_s = servo_options.control_period_s;
      return std::make_unique<servo::GlobalOpenLoopServo>(views, model, o);
    }
    case Method::kDinoBot: {
      servo::DinoBotServoOptions o = options.dinobot;
      o.six_dof = servo_options.six_dof;
      o.control_period_s = servo_options.control_period_s;
      return std::make_unique<servo::DinoBotServo>(views, model, o);
    }
    case Method::kRoboTap: {
      servo::RoboTapServoOptions o = options.robotap;
      o.six_dof = servo_options.six_dof;
      o.control_period_s = servo_options.control_period_s;
      return std::make_unique<servo::RoboTapServo>(views, model, o);
    }
  }
  throw std::invalid_argument("unknown method");
}

namespace {

// Fields of a demo that must agree with each other and with the task (issue 23: a plan whose
// paradigm is not the task's, or an X_RB that is not where bottleneck_state puts the TCP, loaded
// and was replayed). The load-time checks of demo::LoadDemonstration cover each file alone;
// these need the task and the robot's kinematics. X_RB is FK(bottleneck_state) when recorded:
// 0.1 mm / 1 mrad allows for an X_RB written with fewer digits by another tool.
void CheckDemoAgreesWithItself(const demo::Demonstration& demo, const tasks::TaskSpec& task) {
  const std::string yaml =
      demo.loaded_from.empty() ? "demo.yaml" : (demo.loaded_from / "demo.yaml").string();
  if (demo.plan.paradigm != task.paradigm) {
    throw config::ConfigError(std::string("the demonstration's plan.paradigm is ") +
                              coordination::ToString(demo.plan.paradigm) + ", the task " +
                              task.name + "'s is " + coordination::ToString(task.paradigm) + " (" +
                              yaml + " plan.paradigm)");
  }
  const kinematics::ArmModel model =
      kinematics::ArmModel::FromDescription(robot::DefaultRobotDescription(), demo.servo_arm);
  const Pose X_RB_fk =
      model.TcpPose(demo.bottleneck_state.position_rad[robot::Index(demo.servo_arm)]);
  constexpr double kToleranceM = 1e-4, kToleranceRad = 1e-3;
  const double dt_m = geometry::TranslationDistance(X_RB_fk, demo.X_RB);
  const double dr_rad = geometry::RotationDistance(X_RB_fk, demo.X_RB);
  if (dt_m > kToleranceM || dr_rad > kToleranceRad) {
    char buffer[256];
    std::snprintf(buffer, sizeof(buffer),
                  "the demonstration's X_RB is %.2f mm / %.3f deg from the TCP pose its "
                  "bottleneck_state gives (forward kinematics of the %s arm; ",
                  1e3 * dt_m, dr_rad * 180.0 / M_PI, robot::ToString(demo.servo_arm));
    throw config::ConfigError(buffer + yaml + " X_RB, bottleneck_state)");
  }
}

}  // namespace

TrialResult RunTrial(const demo::Demonstration& demo, const tasks::TaskSpec& task,
                     const TrialOptions& options, const TrialProgress& progress) {
  const auto wall_start = std::chrono::steady_clock::now();
  auto say = [&](const std::string& what) {
    if (progress) progress(what);
  };
  if (demo.task != task.name) {
    throw std::invalid_argument("the demonstration was recorded for task '" + demo.task +
                                "', not '" + task.name + "'");
  }
  if (demo.servo_arm != task.servo_arm) {
    throw std::invalid_argument("the demonstration's servo arm differs from the task's");
  }
  CheckDemoAgreesWithItself(demo, task);
  TrialResult result;
  result.task = task.name;
  result.method = options.method;
  result.condition = options.condition;
  result.seed = options.seed;

  // --- Set-up (ground truth allowed: this is the experimenter placing things) -------------
  // The set-up takes seconds (the world, the servo's demo-side features): a stop asked for
  // meanwhile is honoured between its parts, not only once the servo runs.
  auto interrupted_in_setup = [&](const char* when) {
    if (options.stop == nullptr || !options.stop->load()) return false;
    result.interrupted = true;
    result.failure_stage = "setup";
    result.failure_reason = std::string("interrupted ") + when;
    result.wall_s = SecondsSince(wall_start);
    return true;
  };
  sim::WorldOptions world_options = options.world;
  world_options.seed = options.seed;
  world_options.stop = options.stop;  // The World's construction honours it between its parts.
  result.placement = tasks::SampleTestPlacement(task, options.condition, options.seed);
  Pose X_RO_demo;  // The task object as the demo's world had it.
  std::unique_ptr<sim::World> world;
  try {
    world = tasks::MakeTestWorld(task, &result.placement, world_options, &X_RO_demo);
  } catch (const sim::WorldBuildInterrupted&) {
    interrupted_in_setup("while the world was built");
    return result;
  }
  // Before anything moves: another robot or camera than the demo's is a bad input.
  if (!demo.sim_lab.empty() && demo.sim_lab != world->LabDescription()) {
    throw config::ConfigError(
        "the demonstration was recorded on another simulated robot and cameras (demo.yaml "
        "sim_lab: " +
        demo.sim_lab + ") than this trial's world (" + world->LabDescription() +
        "); set world.reality.robot_seed and the kinematic and intrinsics error settings to "
        "the demo's (its config.yaml), or record a new demo");
  }
  CheckCamerasMatchDemo(demo, *world);
  if (interrupted_in_setup("after the world was built")) return result;
  const Pose X_RO_test = world->ObjectPose(task.task_object);
  // Where the objects lay before the trial (conditions with `relative_to: start`).
  const tasks::StartPoses start_poses = tasks::RecordStartPoses(*world, task.success);
  // The evaluator watches what the hands hold from here on (task `holds:`): a loss stops the
  // trial at once with cause "dropped" instead of servoing and replaying an empty hand.
  tasks::HoldWatch hold_watch(*world, task);
  // A lost object fails with its own cause, not a servo or task one (checked here, after the
  // servo and after the replay).
  auto dropped = [&] {
    if (hold_watch.lost().empty()) return false;
    result.failure_stage = "dropped";
    result.failure_reason = hold_watch.lost();
    say("dropped: " + result.failure_reason);
    result.wall_s = SecondsSince(wall_start);
    return true;
  };
  // A broken simulation is not a result of the method (issue 20: every MuJoCo warning fails
  // the trial with cause physics, never as a servo or task failure). The arms touching each
  // other is a failure of its own (issue 20), not a task failure. Both end the trial at once
  // (a real robot halts on a collision; a broken simulation has nothing left to measure):
  // checked after the set-up and every control period of the servo and the replay.
  const auto simulation_broke = [&] {
    return !world->physics_problem().empty() || !world->arm_collision().empty();
  };
  auto physics_failed = [&] {
    if (!world->physics_problem().empty()) {
      result.failure_stage = "physics";
      result.failure_reason = world->physics_problem();
    } else if (!world->arm_collision().empty()) {
      result.failure_stage = "collision";
      result.failure_reason = world->arm_collision();
    } else {
      return false;
    }
    say(result.failure_stage + " failed: " + result.failure_reason);
    result.wall_s = SecondsSince(wall_start);
    return true;
  };
  // In the order of the checks after the servo and the replay: a broken simulation first (an
  // object it dropped is not the cause).
  if (physics_failed() || dropped()) return result;
  const robot::Arm arm = task.servo_arm;
  // Where the TCP truly was at the demo's bottleneck: demo.X_RB is the controller's forward
  // kinematics of the readings, which the robot's kinematic errors (reality.robot) put off by
  // about a millimetre; the same robot (robot_seed) places the TCP here.
  const Pose X_RB_true = world->TrueTcpPoseAtReading(arm, demo.bottleneck_state.q(arm));
  const Pose X_RBt_true = tasks::TrueTestBottleneck(X_RO_demo, X_RO_test, X_RB_true);
  if (options.method == Method::kDinoBot || options.method == Method::kRoboTap) {
    const Pose X_RE_start = BaselineStartPose(X_RBt_true, options, options.seed);
    std::string why;
    if (!tasks::MoveTcpLinear(*world, arm, X_RE_start, 0.1, 0.5, &why)) {
      result.failure_stage = "setup";
      result.failure_reason = "cannot place the arm above the bottleneck: " + why;
      result.wall_s = SecondsSince(wall_start);
      return result;
    }
  }
  say("set up: " + std::string(tasks::ToString(options.condition)) + ", object turned by " +
      std::to_string(static_cast<int>(std::lround(result.placement.yaw_rad * 180.0 / M_PI))) +
      " deg");

  // --- Servo (controller side: interfaces and the demo only) ------------------------------
  const kinematics::ArmModel model =
      kinematics::ArmModel::FromDescription(world->robot_description(), arm);
  std::unique_ptr<servo::VisualServo> servo;
  try {
    servo = MakeServo(ViewsFromDemo(demo), model, options);
  } catch (const std::invalid_argument& e) {
    // The options and the demo files were checked when they were read: what is left is a method
    // that cannot use this demo (a baseline finding too few features on a plain object), a
    // failure of the method, not of the program.
    result.failure_stage = "servo";
    result.failure_reason = std::string("the method cannot start from this demo: ") + e.what();
    say("servo: " + result.failure_reason);
    result.wall_s = SecondsSince(wall_start);
    return result;
  }
  if (interrupted_in_setup("while the servo was made")) return result;
  sim::SimRobot robot(world.get());
  sim::SimCamera global(world.get(), kGlobalCamera);
  sim::SimCamera wrist(world.get(), kWristCamera);
  // The controller sees these three; with a recording they are the recording decorators.
  robot::Robot* servo_robot = &robot;
  robot::RgbdCamera* servo_global = &global;
  robot::RgbdCamera* servo_wrist = &wrist;
  std::unique_ptr<playback::Recorder> recorder;
  std::unique_ptr<playback::RecordingRobot> recording_robot;
  std::unique_ptr<playback::RecordingCamera> recording_global, recording_wrist;
  if (!options.record_dir.empty()) {
    recorder = std::make_unique<playback::Recorder>(options.record_dir, robot.control_period_s());
    recording_robot = std::make_unique<playback::RecordingRobot>(robot, recorder.get());
    recording_global = std::make_unique<playback::RecordingCamera>(global, recorder.get());
    recording_wrist = std::make_unique<playback::RecordingCamera>(wrist, recorder.get());
    servo_robot = recording_robot.get();
    servo_global = recording_global.get();
    servo_wrist = recording_wrist.get();
  }
  servo::ServoRunOptions run_options;
  // The servo stops on the user's stop, a dropped object or a broken simulation (on_step).
  std::atomic<bool> stop_servo{false};
  run_options.stop = &stop_servo;
  servo::Stage last_stage = servo::Stage::kFailed;
  cv::Mat last_global, last_wrist;
  servo::PixelPairs last_global_pairs, last_wrist_pairs;              // What was matched on them.
  double last_global_t_s = std::numeric_limits<double>::quiet_NaN();  // When they were read.
  double last_wrist_t_s = std::numeric_limits<double>::quiet_NaN();
  run_options.on_step = [&](const servo::StepRecord& record, const camera::RgbdFrame* g,
                            const camera::RgbdFrame* w) {
    if (!hold_watch.Check(*world, "during the servo").empty() || simulation_broke() ||
        (options.stop != nullptr && options.stop->load())) {
      stop_servo.store(true);
    }
    if (g != nullptr) {
      last_global = g->rgb;
      last_global_pairs = record.global_pairs;
      last_global_t_s = record.t_s;
    }
    // ODIL's registration is delivered some steps after its frame (servo/global_worker.h); the
    // servo reads no other global frame meanwhile, so the pairs belong to the last one.
    if (g == nullptr && !record.global_pairs.empty()) last_global_pairs = record.global_pairs;
    if (w != nullptr) {
      last_wrist = w->rgb;
      last_wrist_pairs = record.wrist_pairs;
      last_wrist_t_s = record.t_s;
    }
    if (record.stage != last_stage) {
      say(std::string(servo::ToString(record.stage)) + " at " +
          std::to_string(record.t_s).substr(0, 5) + " s" +
          (record.event.empty() ? "" : ": " + record.event));
      last_stage = record.stage;
      const std::string stage = servo::ToString(record.stage);
      result.stage_frames.push_back(
          {record.stage == servo::Stage::kConverged ? stage : stage + " begins", record.t_s,
           last_global.clone(), last_wrist.clone(), last_global_pairs, last_wrist_pairs,
           last_global_t_s, last_wrist_t_s});
    }
    if (options.on_status) {
      TrialStatus status;
      status.phase = TrialStatus::Phase::kServo;
      status.t_s = record.t_s;
      status.bound_s = ServoTimeout(options);
      status.stage = record.stage;
      status.error_m = record.error_translation_m;
      status.error_rad = record.error_rotation_rad;
      status.wrist_matches = record.wrist_matches;
      status.wrist_inliers = record.wrist_inliers;
      status.compute_ms = record.compute_ms;
      options.on_status(status);
    }
    if (options.keep_frames) {
      result.video.push_back({record.t_s, servo::ToString(record.stage),
                              g != nullptr ? g->rgb.clone() : cv::Mat(),
                              w != nullptr ? w->rgb.clone() : cv::Mat()});
    }
  };
  // One thread for Open3D and OpenCV: their results must not depend on scheduling, so that a
  // trial repeats bit for bit and its recording plays back exactly (random_seed.h).
  perception::UseOneLibraryThread();
  result.servo = servo::RunServo(*servo, *servo_robot, *servo_global, *servo_wrist, run_options);
  const bool user_stopped = options.stop != nullptr && options.stop->load();
  if (result.servo.failure_reason == "interrupted" && !user_stopped) {
    // Stopped by the evaluator (on_step above), not by the user: the trial's cause follows.
    result.servo.failure_reason =
        "stopped by the evaluator: a dropped object or a broken simulation";
  }
  if (recorder) FinishRecording(*recorder, task, options, result.servo);
  const Pose X_RE_true = world->TcpPoseInRobot(arm);
  result.servo_error_m = geometry::TranslationDistance(X_RE_true, X_RBt_true);
  result.servo_error_rad = geometry::RotationDistance(X_RE_true, X_RBt_true);
  if (!result.servo.converged) {  // Else the "converged" frame is the servo's end.
    result.stage_frames.push_back({"servo ends", world->time_s(), last_global.clone(),
                                   last_wrist.clone(), last_global_pairs, last_wrist_pairs,
                                   last_global_t_s, last_wrist_t_s});
  }
  if (!last_global.empty()) {
    result.key_frames.push_back({"global_final", last_global.clone(), last_global_pairs});
  }
  if (!last_wrist.empty()) {
    result.key_frames.push_back({"wrist_final", last_wrist.clone(), last_wrist_pairs});
  }
  if (physics_failed() || dropped()) return result;
  if (result.servo.failure_reason == "interrupted") {
    result.interrupted = true;
    result.failure_stage = "servo";
    result.failure_reason = "interrupted";
    result.wall_s = SecondsSince(wall_start);
    return result;
  }
  if (!result.servo.converged || !result.servo.X_RBt) {
    result.failure_stage = "servo";
    result.failure_reason = result.servo.failure_reason;
    result.wall_s = SecondsSince(wall_start);
    return result;
  }

  // --- Adaptation (Eq. 1) and replay --------------------------------------------------------
  const Pose dX_RO = coordination::ObjectPoseChange(demo.X_RB, *result.servo.X_RBt);
  const Pose dX_RO_true = X_RO_test * X_RO_demo.inverse();
  result.dX_RO_error_m = geometry::TranslationDistance(dX_RO, dX_RO_true);
  result.dX_RO_error_rad = geometry::RotationDistance(dX_RO, dX_RO_true);
  coordination::AdaptContext context(world->robot_description(), AdaptCollisionOptions());
  context.collision_model().AddTable(task.scene.table_center, task.scene.table_size);
  const coordination::AdaptResult adapted = coordination::Adapt(
      demo.plan, demo.trajectory, dX_RO, robot.ReadJointState(), context, options.adapt);
  result.adapt_status = adapted.status;
  result.phases = adapted.phases;
  if (!adapted.ok()) {
    result.failure_stage = "adapt";
    result.failure_reason = std::string(coordination::ToString(adapted.status)) + ": " +
                            adapted.message;
    result.wall_s = SecondsSince(wall_start);
    return result;
  }
  say("executing the adapted trajectory (" +
      std::to_string(adapted.trajectory.duration_s()).substr(0, 4) + " s)");
  // With a video asked for, the replay is in it too: both cameras every fifth period (0.5 s at
  // 10 Hz), rendered only then (the controller needs no images while it replays).
  // The replay stops on the user's stop, a dropped object or a broken simulation, checked
  // every period.
  std::atomic<bool> stop_replay{false};
  const double servo_end_s = result.video.empty() ? 0.0 : result.video.back().t_s;
  int period = 0;
  const std::function<void(double)> on_period = [&](double t_s) {
    if (!hold_watch.Check(*world, "during the replay").empty() || simulation_broke() ||
        (options.stop != nullptr && options.stop->load())) {
      stop_replay.store(true);
    }
    constexpr int kReplayFrameEvery = 5;
    if (!options.keep_frames || ++period % kReplayFrameEvery != 0) return;
    result.video.push_back({servo_end_s + t_s, "replay",
                            world->CaptureCamera(kGlobalCamera, false).frame.rgb.clone(),
                            world->CaptureCamera(kWristCamera, false).frame.rgb.clone()});
  };
  result.execution_s =
      Execute(robot, adapted.trajectory, &stop_replay, options.on_status, on_period);
  if (physics_failed() || dropped()) return result;
  if (options.stop != nullptr && options.stop->load()) {
    result.interrupted = true;
    result.failure_stage = "execute";
    result.failure_reason = "interrupted";
    result.wall_s = SecondsSince(wall_start);
    return result;
  }

  // --- Evaluation (ground truth) ------------------------------------------------------------
  result.outcome = tasks::Evaluate(*world, task, &start_poses);
  for (const sim::ObjectInstance& o : world->scene().objects) {
    result.final_poses_true.emplace_back(o.name, world->ObjectPose(o.name));
  }
  result.final_poses_true.emplace_back("tcp_left", world->TcpPoseInRobot(robot::Arm::kLeft));
  result.final_poses_true.emplace_back("tcp_right", world->TcpPoseInRobot(robot::Arm::kRight));
  result.success = result.outcome.success;
  if (!result.success) {
    result.failure_stage = "task";
    result.failure_reason = result.outcome.reason;
  }
  {
    sim::Capture final_global = world->CaptureCamera(kGlobalCamera, false);
    result.key_frames.push_back({"global_after_task", final_global.frame.rgb, {}});
    result.stage_frames.push_back({"after the replay",
                                   world->time_s(),
                                   final_global.frame.rgb,
                                   world->CaptureCamera(kWristCamera, false).frame.rgb,
                                   {},
                                   {},
                                   world->time_s(),
                                   world->time_s()});
  }
  say(result.success ? "task succeeded" : "task failed: " + result.failure_reason);
  result.wall_s = SecondsSince(wall_start);
  return result;
}

planning::CollisionModelOptions AdaptCollisionOptions() {
  // 2 mm of padding (not the planner's default 5 mm): the stabilize arm's grasp sits a few cm
  // from the servo arm at the bottleneck (insert_pencil), closer than 2 x 5 mm between some
  // capsules once the object has turned, while MuJoCo's geometry does not touch.
  planning::CollisionModelOptions collision;
  collision.padding_m = 0.002;
  return collision;
}

}  // namespace odil::trial
