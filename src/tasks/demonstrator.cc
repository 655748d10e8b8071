#include "odil/tasks/demonstrator.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>

#include "odil/geometry/so3.h"
#include "odil/kinematics/arm_model.h"
#include "odil/kinematics/differential_ik.h"
#include "odil/kinematics/ik.h"

namespace odil::tasks {

using geometry::Pose;
using robot::Arm;
using robot::ArmJoints;

void DemonstratorOptions::Validate() const {
  if (!(bottleneck_speed_m_s > 0.0 && bottleneck_speed_m_s <= 1.0)) {
    throw std::invalid_argument("DemonstratorOptions.bottleneck_speed_m_s must be in (0, 1] m/s");
  }
  if (!(bottleneck_settle_s >= 0.0 && bottleneck_settle_s <= 10.0)) {
    throw std::invalid_argument("DemonstratorOptions.bottleneck_settle_s must be in [0, 10] s");
  }
  if (!(max_joint_step_rad > 0.0 && max_joint_step_rad <= M_PI)) {
    throw std::invalid_argument("DemonstratorOptions.max_joint_step_rad must be in (0, pi] rad");
  }
  if (!target_offset_m.allFinite()) {
    throw std::invalid_argument("DemonstratorOptions.target_offset_m must be finite");
  }
}

namespace {

// Minimum-jerk timing s(τ) = 10τ³ - 15τ⁴ + 6τ⁵: zero velocity and acceleration at both ends,
// as a calm human hand moves, so the grasped objects are not jerked.
double MinimumJerk(double tau) {
  const double t = std::clamp(tau, 0.0, 1.0);
  return t * t * t * (10.0 + t * (-15.0 + 6.0 * t));
}

int Periods(double duration_s, double period_s) {
  return std::max(0, static_cast<int>(std::ceil(duration_s / period_s - 1e-9)));
}

coordination::PrimitiveKind KindOf(PrimitiveLabel label) {
  switch (label) {
    case PrimitiveLabel::kStabilize:
      return coordination::PrimitiveKind::kStabilize;
    case PrimitiveLabel::kRearrange:
      return coordination::PrimitiveKind::kRearrange;
    default:
      return coordination::PrimitiveKind::kAct;
  }
}

// Drives both arms at the control period, keeping the commanded joint targets and gripper
// commands, and records samples while `recording`.
/// Thrown by Runner::Step when DemonstratorOptions::stop is set; caught in RecordDemonstration.
struct Interrupted {};

class Runner {
 public:
  Runner(sim::World& world, const DemonstratorOptions& options)
      : world_(world),
        options_(options),
        models_{kinematics::ArmModel::FromDescription(world.robot_description(), Arm::kLeft),
                kinematics::ArmModel::FromDescription(world.robot_description(), Arm::kRight)},
        solvers_{kinematics::IkSolver(models_[0]), kinematics::IkSolver(models_[1])},
        differential_{kinematics::DifferentialIk(models_[0]),
                      kinematics::DifferentialIk(models_[1])} {
    const robot::JointState js = world_.joint_state();
    for (int a = 0; a < robot::kNumArms; ++a) {
      q_cmd_[a] = js.position_rad[a];
      gripper_[a].opening_m = js.gripper_opening_m[a];
      gripper_[a].force_n = world_.robot_description().arms[a].gripper.finger_max_force_n;
    }
    // Near-seed IK only: no random restarts, which could land on another branch mid-line; a
    // generous work budget (near-seed solves take a few iterations).
    ik_.mode = kinematics::IkMode::k6Dof;
    ik_.max_restarts = 0;
    ik_.max_iterations = 200000;
  }

  const kinematics::ArmModel& model(Arm arm) const { return models_[robot::Index(arm)]; }
  const ArmJoints& q_cmd(Arm arm) const { return q_cmd_[robot::Index(arm)]; }
  GripperCommand& gripper(Arm arm) { return gripper_[robot::Index(arm)]; }
  Pose CommandedTcp(Arm arm) const { return model(arm).TcpPose(q_cmd(arm)); }

  void SetGripper(Arm arm, GripperCommand g) {
    gripper(arm) = g;
    world_.SetGripperTarget(arm, g.opening_m, g.force_n);
  }

  /// The first sample is `at_start`, the reading the bottleneck was recorded with (each read
  /// carries new encoder noise, reality.robot; the trajectory starts exactly at the bottleneck).
  void StartRecording(coordination::JointTrajectory* trajectory,
                      const robot::JointState& at_start) {
    trajectory_ = trajectory;
    t0_s_ = world_.time_s();
    Record(&at_start);
  }
  double now_s() const { return world_.time_s() - t0_s_; }

  void Step() {
    if (options_.stop != nullptr && options_.stop->load()) throw Interrupted();
    for (Arm arm : {Arm::kLeft, Arm::kRight}) world_.SetArmTarget(arm, q_cmd(arm));
    world_.AdvanceControlPeriod();
    if (trajectory_ != nullptr) Record();
  }

  void Wait(double duration_s) {
    for (int k = Periods(duration_s, world_.options().control_period_s); k > 0; --k) Step();
  }

  // Moves the arms with targets along Cartesian lines over the same duration (the longest
  // needed). Returns false with a message if IK fails.
  bool MoveLines(const std::array<std::optional<Pose>, robot::kNumArms>& targets,
                 const std::array<double, robot::kNumArms>& speed_m_s,
                 const std::array<double, robot::kNumArms>& angular_speed_rad_s,
                 double min_duration_s, std::string* message) {
    std::array<Pose, robot::kNumArms> start;
    double duration_s = 0.0;
    bool any = false;
    for (int a = 0; a < robot::kNumArms; ++a) {
      if (!targets[a]) continue;
      any = true;
      start[a] = CommandedTcp(static_cast<Arm>(a));
      duration_s =
          std::max({duration_s, min_duration_s,
                    geometry::TranslationDistance(start[a], *targets[a]) / speed_m_s[a],
                    geometry::RotationDistance(start[a], *targets[a]) / angular_speed_rad_s[a]});
    }
    if (!any) return true;
    const int n = std::max(1, Periods(duration_s, world_.options().control_period_s));
    for (int k = 1; k <= n; ++k) {
      const double s = MinimumJerk(static_cast<double>(k) / n);
      for (int a = 0; a < robot::kNumArms; ++a) {
        if (!targets[a]) continue;
        const Arm arm = static_cast<Arm>(a);
        const Pose X_RE = geometry::Interpolate(start[a], *targets[a], s);
        q_cmd_[a] = NextTarget(arm, X_RE);
      }
      Step();
    }
    // Where damped steps (near a singularity) left a residual, converge onto the targets.
    for (int k = 0; k < kMaxCorrectionPeriods; ++k) {
      bool converged = true;
      for (int a = 0; a < robot::kNumArms; ++a) {
        if (!targets[a]) continue;
        const kinematics::TaskError e = kinematics::ComputeTaskError(
            kinematics::IkMode::k6Dof, CommandedTcp(static_cast<Arm>(a)), *targets[a]);
        if (e.position_m > kReachedPositionM || e.rotation_rad > kReachedRotationRad) {
          converged = false;
          q_cmd_[a] = NextTarget(static_cast<Arm>(a), *targets[a]);
        }
      }
      if (converged) return true;
      Step();
    }
    for (int a = 0; a < robot::kNumArms; ++a) {
      if (!targets[a]) continue;
      const kinematics::TaskError e = kinematics::ComputeTaskError(
          kinematics::IkMode::k6Dof, CommandedTcp(static_cast<Arm>(a)), *targets[a]);
      if (e.position_m > kReachedPositionM || e.rotation_rad > kReachedRotationRad) {
        if (message != nullptr) {
          std::ostringstream m;
          m << "the " << robot::ToString(static_cast<Arm>(a)) << " arm cannot reach "
            << targets[a]->translation().transpose() << " (m in R): " << e.position_m << " m and "
            << e.rotation_rad << " rad away after " << kMaxCorrectionPeriods
            << " correction periods";
          *message = m.str();
        }
        return false;
      }
    }
    return true;
  }

 private:
  // The next joint target towards X_RE: position IK from a posture-pulled seed when it lands
  // within max_joint_step_rad of the current target; otherwise (IK failed, or its solution is
  // on another branch, as near the wrist singularity q6 = 0) one damped least-squares step
  // towards X_RE, which bounds joint speeds at the price of lagging behind the line for a
  // while.
  ArmJoints NextTarget(Arm arm, const Pose& X_RE) {
    const int a = robot::Index(arm);
    const kinematics::IkResult ik = solvers_[a].Solve(X_RE, PostureSeed(arm), ik_);
    if (ik.ok() && (ik.q - q_cmd_[a]).cwiseAbs().maxCoeff() <= options_.max_joint_step_rad) {
      return ik.q;
    }
    const double dt = world_.options().control_period_s;
    const Pose X_RE_now = CommandedTcp(arm);
    geometry::Vector6d V_RE;
    V_RE.head<3>() = (X_RE.translation() - X_RE_now.translation()) / dt;
    V_RE.tail<3>() = geometry::LogSO3(X_RE.rotation() * X_RE_now.rotation().inverse()) / dt;
    const kinematics::DifferentialIkResult step = differential_[a].Compute(q_cmd_[a], V_RE, dt);
    return step.ok() ? step.q_next_rad : q_cmd_[a];
  }
  /// A move has arrived when the commanded TCP is this close to its target: well below the
  /// 2 mm clearances the tasks need.
  static constexpr double kReachedPositionM = 2e-4;
  static constexpr double kReachedRotationRad = 2e-3;
  /// Periods allowed to converge after the line (3 s).
  static constexpr int kMaxCorrectionPeriods = 30;

  // The IK seed: the last target moved through the Jacobian's null space towards the home
  // posture. A teacher keeps the elbow comfortable; without this pull the minimum-norm steps of
  // near-seed IK drift the 7-DoF arm towards the wrist singularity (q6 = 0) over long top-down
  // moves, where the next target then needs a joint jump.
  ArmJoints PostureSeed(Arm arm) const {
    const int a = robot::Index(arm);
    const ArmJoints& q = q_cmd_[a];
    const kinematics::ArmJacobian J = models_[a].Jacobian(q);
    // Regularised so that the projector stays bounded near singularities.
    const Eigen::Matrix<double, 6, 6> JJt =
        J * J.transpose() + kNullSpaceDamping * Eigen::Matrix<double, 6, 6>::Identity();
    const Eigen::Matrix<double, robot::kArmDof, robot::kArmDof> N =
        Eigen::Matrix<double, robot::kArmDof, robot::kArmDof>::Identity() -
        J.transpose() * JJt.ldlt().solve(J);
    ArmJoints step = kPosturePullPerPeriod * (N * (models_[a].home() - q));
    const double largest = step.cwiseAbs().maxCoeff();
    if (largest > kMaxPostureStepRad) step *= kMaxPostureStepRad / largest;
    return q + step;
  }
  static constexpr double kNullSpaceDamping = 1e-6;
  /// Fraction of the null-space distance to home closed per period: slow enough (~2 s time
  /// constant) that the joint motion it adds is small next to the task's.
  static constexpr double kPosturePullPerPeriod = 0.05;
  static constexpr double kMaxPostureStepRad = 0.02;

  void Record(const robot::JointState* reading = nullptr) {
    const robot::JointState js = reading != nullptr ? *reading : world_.joint_state();
    trajectory_->t_s.push_back(trajectory_->t_s.empty() ? 0.0 : now_s());
    for (int a = 0; a < robot::kNumArms; ++a) {
      trajectory_->q_rad[a].push_back(js.position_rad[a]);
      trajectory_->gripper_opening_m[a].push_back(gripper_[a].opening_m);
      trajectory_->gripper_force_n[a].push_back(gripper_[a].force_n);
    }
  }

  sim::World& world_;
  DemonstratorOptions options_;
  std::array<kinematics::ArmModel, robot::kNumArms> models_;
  std::array<kinematics::IkSolver, robot::kNumArms> solvers_;
  std::array<kinematics::DifferentialIk, robot::kNumArms> differential_;
  kinematics::IkOptions ik_;
  std::array<ArmJoints, robot::kNumArms> q_cmd_;
  std::array<GripperCommand, robot::kNumArms> gripper_;
  coordination::JointTrajectory* trajectory_ = nullptr;
  double t0_s_ = 0.0;
};

int WristCameraIndex(const sim::World& world, Arm arm) {
  for (int i = 0; i < world.num_cameras(); ++i) {
    if (world.camera_mount(i) == robot::CameraMount::kEyeInHand && world.camera_arm(i) == arm) {
      return i;
    }
  }
  return -1;
}

demo::BottleneckView Capture(sim::World& world, int camera) {
  sim::Capture c = world.CaptureCamera(camera, /*with_labels=*/true);
  demo::BottleneckView view;
  view.camera = world.camera_name(camera);
  view.frame = std::move(c.frame);
  view.mask = c.task_mask;
  view.X_extrinsics = world.calibrated_extrinsics(camera);
  return view;
}

}  // namespace

bool MoveTcpLinear(sim::World& world, Arm arm, const Pose& X_RE_target, double speed_m_s,
                   double settle_s, std::string* message) {
  Runner runner(world, DemonstratorOptions{});
  std::array<std::optional<Pose>, robot::kNumArms> targets;
  targets[robot::Index(arm)] = X_RE_target;
  const std::array<double, 2> speed{speed_m_s, speed_m_s};
  // 0.5 rad/s: a calm human wrist; 0.5 s at least so that short moves start smoothly.
  const std::array<double, 2> angular{0.5, 0.5};
  if (!runner.MoveLines(targets, speed, angular, 0.5, message)) return false;
  runner.Wait(settle_s);
  return true;
}

namespace {
DemonstratorResult RecordDemonstrationUntilStopped(sim::World& world, const TaskSpec& task,
                                                   const DemonstratorOptions& options);
}  // namespace

DemonstratorResult RecordDemonstration(sim::World& world, const TaskSpec& task,
                                       const DemonstratorOptions& options) {
  options.Validate();
  try {
    return RecordDemonstrationUntilStopped(world, task, options);
  } catch (const Interrupted&) {
    DemonstratorResult result;
    result.status = DemonstratorStatus::kInterrupted;
    result.message =
        "interrupted (Ctrl-C or SIGTERM) at t = " + std::to_string(world.time_s()).substr(0, 5) +
        " s of simulation";
    return result;
  }
}

namespace {
DemonstratorResult RecordDemonstrationUntilStopped(sim::World& world, const TaskSpec& task,
                                                   const DemonstratorOptions& options) {
  DemonstratorResult result;
  demo::Demonstration& d = result.demonstration;
  d.task = task.name;
  d.created_by =
      "odil sim demonstrator, task " + task.name + ", seed " + std::to_string(options.seed);
  d.sim_lab = world.LabDescription();
  d.servo_arm = task.servo_arm;
  d.plan.paradigm = task.paradigm;
  d.plan.servo_arm = task.servo_arm;

  const int wrist = WristCameraIndex(world, task.servo_arm);
  if (wrist < 0) {
    throw std::invalid_argument(std::string("task '") + task.name + "': the servo arm (" +
                                robot::ToString(task.servo_arm) + ") carries no wrist camera");
  }

  Runner runner(world, options);
  for (const InitialGrasp& g : task.initial_grasps) runner.gripper(g.arm) = {0.0, g.force_n};
  // A teacher sees where the handed object sits in the hand (reality.hands.grasp_play) and aims
  // the object, not the hand: object-relative targets of an arm holding one from the start are
  // moved by the grasp's deviation from the task's X_EO, X_RE' = X_RE X_EO X_EO_actual⁻¹.
  std::array<Pose, robot::kNumArms> X_E_correction{Pose::Identity(), Pose::Identity()};
  for (const InitialGrasp& g : task.initial_grasps) {
    const Pose X_EO_actual = world.TcpPoseInRobot(g.arm).inverse() * world.ObjectPose(g.object);
    X_E_correction[robot::Index(g.arm)] = g.X_EO * X_EO_actual.inverse();
  }

  // 1. The human moves the servo arm to the bottleneck (not recorded) and lets it settle.
  const Pose X_RB_target = world.ObjectPose(task.task_object) * task.X_OB;
  {
    std::array<std::optional<Pose>, robot::kNumArms> targets;
    targets[robot::Index(task.servo_arm)] = X_RB_target;
    const std::array<double, 2> speed{options.bottleneck_speed_m_s, options.bottleneck_speed_m_s};
    const std::array<double, 2> angular{0.5, 0.5};
    if (!runner.MoveLines(targets, speed, angular, 0.5, &result.message)) {
      result.message = "moving to the bottleneck: " + result.message;
      return result;
    }
  }
  const double arrived_s = world.time_s();
  runner.Wait(options.bottleneck_settle_s);

  // 2. Bottleneck images and the bottleneck pose from FK of the measured joints. A frame shows
  // the world its age before it is read (reality.timing, as a real camera's pipeline does):
  // with an age above the settle, the first frames would show the arm still on its way (a 1 s
  // age put every demo's bottleneck images 29 mm off, and every trial failed). They are read
  // again, once, when they can show the arm kShownStillS after it arrived. Ages up to the settle
  // minus that (0.15 s; the defaults are 70 and 100 ms) keep the first frames, as before.
  constexpr double kShownStillS = 0.35;
  for (int attempt = 0;; ++attempt) {
    d.bottleneck_state = world.joint_state();
    d.X_RB = runner.model(task.servo_arm).TcpPose(d.bottleneck_state.q(task.servo_arm));
    d.global = Capture(world, 0);
    d.wrist = Capture(world, wrist);
    const double missing_s =
        arrived_s + kShownStillS - std::min(d.global.frame.stamp_s, d.wrist.frame.stamp_s);
    if (missing_s <= 1e-9 || attempt > 0) break;  // (Rounding: an age of exactly 0.15 s.)
    runner.Wait(missing_s);
  }

  // 3. The demonstration proper, recorded from the bottleneck on (t = 0).
  runner.StartRecording(&d.trajectory, d.bottleneck_state);
  std::map<std::string, Pose> X_RO_start;  // Object poses when the demonstration began.
  for (const sim::ObjectInstance& o : world.scene().objects) {
    X_RO_start[o.name] = world.ObjectPose(o.name);
  }
  struct OpenPrimitive {
    bool open = false;
    coordination::Primitive primitive;
  };
  std::array<OpenPrimitive, robot::kNumArms> open;
  auto close_primitive = [&](int a, double t_end_s) {
    if (!open[a].open) return;
    open[a].primitive.t_end_s = t_end_s;
    d.plan.primitives[a].push_back(open[a].primitive);
    open[a].open = false;
  };

  for (const Phase& phase : task.script) {
    const double t_begin_s = runner.now_s();
    // Primitive labels switch at the phase start.
    for (int a = 0; a < robot::kNumArms; ++a) {
      const auto& action = phase.arms[a];
      if (!action || action->primitive == PrimitiveLabel::kUnchanged) continue;
      close_primitive(a, t_begin_s);
      if (action->primitive == PrimitiveLabel::kNone) continue;
      open[a].open = true;
      open[a].primitive = coordination::Primitive{};
      open[a].primitive.kind = KindOf(action->primitive);
      open[a].primitive.t_begin_s = t_begin_s;
      if (open[a].primitive.kind == coordination::PrimitiveKind::kRearrange) {
        for (const auto& step : task.script) {  // The object of its first object-relative move.
          if (step.arms[a] && step.arms[a]->move && !step.arms[a]->move->object.empty()) {
            open[a].primitive.object = step.arms[a]->move->object;
            break;
          }
        }
        if (open[a].primitive.object.empty()) open[a].primitive.object = task.task_object;
      }
    }

    // Moves: targets from the objects' current (ground-truth) poses, as a human sees them.
    std::array<std::optional<Pose>, robot::kNumArms> targets;
    std::array<double, 2> speed{0.05, 0.05}, angular{0.5, 0.5};
    std::array<coordination::KeyPoseFrame, 2> key_frame{coordination::KeyPoseFrame::kObject,
                                                        coordination::KeyPoseFrame::kObject};
    std::array<bool, 2> linear{true, true};
    for (int a = 0; a < robot::kNumArms; ++a) {
      const auto& action = phase.arms[a];
      if (!action || !action->move) continue;
      const MoveSpec& m = *action->move;
      const Arm arm = static_cast<Arm>(a);
      Pose X_RE;
      switch (m.frame) {
        case TargetFrame::kObject:
        case TargetFrame::kObjectNow:
          X_RE = (m.frame == TargetFrame::kObject ? X_RO_start.at(m.object)
                                                  : world.ObjectPose(m.object)) *
                 m.X_FE * X_E_correction[a];
          if (options.offset_arm == arm) {
            X_RE = Pose::FromTranslation(options.target_offset_m) * X_RE;
          }
          break;
        case TargetFrame::kRobot:
          X_RE = m.X_FE;
          key_frame[a] = coordination::KeyPoseFrame::kRobot;
          break;
        case TargetFrame::kRelative: {
          const Pose current = runner.CommandedTcp(arm);
          X_RE = Pose(m.X_FE.rotation() * current.rotation(),
                      current.translation() + m.X_FE.translation());
          break;
        }
      }
      targets[a] = X_RE;
      speed[a] = m.speed_m_s;
      angular[a] = m.angular_speed_rad_s;
      linear[a] = m.linear;
    }
    std::string message;
    if (!runner.MoveLines(targets, speed, angular, phase.min_duration_s, &message)) {
      result.message = "phase '" + phase.name + "': " + message;
      return result;
    }
    const robot::JointState after_move = world.joint_state();

    // Gripper commands after the moves.
    for (int a = 0; a < robot::kNumArms; ++a) {
      const auto& action = phase.arms[a];
      if (!action || !action->gripper) continue;
      const Arm arm = static_cast<Arm>(a);
      GripperCommand g = *action->gripper;
      if (options.gripper_never_closes == arm) {
        g.opening_m = std::max(g.opening_m, runner.gripper(arm).opening_m);
      }
      runner.SetGripper(arm, g);
    }

    // Key poses of stabilize / rearrange primitives: where the arm got to (FK of the measured
    // joints, as a real recording has it) and the gripper command that followed.
    for (int a = 0; a < robot::kNumArms; ++a) {
      const auto& action = phase.arms[a];
      if (!open[a].open || open[a].primitive.kind == coordination::PrimitiveKind::kAct) continue;
      const Arm arm = static_cast<Arm>(a);
      std::vector<coordination::KeyPose>& keys = open[a].primitive.key_poses;
      const bool moved = action && action->move;
      const bool gripped = action && action->gripper;
      if (!moved && !gripped && !keys.empty()) continue;
      if (moved || keys.empty()) {
        coordination::KeyPose key;
        key.X_RE = runner.model(arm).TcpPose(after_move.q(arm));
        key.frame = key_frame[a];
        key.linear = moved ? linear[a] : true;
        keys.push_back(key);
      }
      keys.back().gripper_opening_m = runner.gripper(arm).opening_m;
      keys.back().gripper_force_n = runner.gripper(arm).force_n;
      keys.back().dwell_s = phase.settle_s;
    }

    runner.Wait(phase.settle_s);
    result.phase_windows_s.emplace_back(t_begin_s, runner.now_s());
  }
  for (int a = 0; a < robot::kNumArms; ++a) close_primitive(a, runner.now_s());

  d.trajectory.Validate();
  d.plan.Validate();
  result.status = DemonstratorStatus::kSuccess;
  return result;
}
}  // namespace

}  // namespace odil::tasks
