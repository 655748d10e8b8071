#pragma once
// The dual-arm coordination paradigm (paper Section III-A): a demonstration cut into per-arm
// primitives (act / stabilize / rearrange) under one of four paradigms, and the timed joint
// trajectory that both arms execute on one clock.
//
// This header is the contract between the demonstrator (sim tasks), the demo format (demo) and
// the adaptation (coordination::Adapt*). Everything here is in the robot base frame R.

#include <array>
#include <string>
#include <vector>

#include "odil/geometry/pose.h"
#include "odil/robot/types.h"

namespace odil::coordination {

enum class PrimitiveKind {
  kAct,        ///< Replay the demonstrated motion with its velocity profile.
  kStabilize,  ///< Reach key EE poses (planned), then hold still.
  kRearrange,  ///< Move an object between poses (planned pick and place).
};

enum class Paradigm { kActAct, kStabilizeAct, kRearrangeAct, kRearrangeRearrange };

const char* ToString(PrimitiveKind kind);
const char* ToString(Paradigm paradigm);
/// "act" / "stabilize" / "rearrange"; throws std::invalid_argument naming the value otherwise.
PrimitiveKind PrimitiveKindFromString(const std::string& name);
/// "act-act", "stabilize-act", "rearrange-act", "rearrange-rearrange".
Paradigm ParadigmFromString(const std::string& name);

/// Joint trajectory of both arms sampled on one clock (demo recording, or the adapted plan).
/// Invariant (see Validate): t_s strictly increasing from 0, every per-arm vector as long as t_s.
struct JointTrajectory {
  std::vector<double> t_s;
  std::array<std::vector<robot::ArmJoints>, robot::kNumArms> q_rad;
  /// Commanded finger opening (m) and grip force limit (N) per sample.
  std::array<std::vector<double>, robot::kNumArms> gripper_opening_m;
  std::array<std::vector<double>, robot::kNumArms> gripper_force_n;

  size_t size() const { return t_s.size(); }
  double duration_s() const { return t_s.empty() ? 0.0 : t_s.back(); }
  /// Throws std::invalid_argument describing the first violated invariant.
  void Validate() const;
};

/// Where a key pose lives: attached to the task object (moves with dX_RO, Eq. 1) or fixed in R
/// (e.g. the demonstrated place pose that a rearrange brings the object back to).
enum class KeyPoseFrame { kObject, kRobot };

/// One EE target of a stabilize or rearrange primitive, with the gripper command that follows
/// reaching it.
struct KeyPose {
  geometry::Pose X_RE;          ///< TCP pose in R at demonstration time.
  KeyPoseFrame frame = KeyPoseFrame::kObject;
  /// true: reach it along a straight Cartesian line from the previous key pose (approach /
  /// retreat near the object); false: plan a collision-free motion (OMPL + FCL).
  bool linear = false;
  double gripper_opening_m = 0.0;
  double gripper_force_n = 0.0;
  double dwell_s = 0.0;  ///< Time to wait after the gripper command (let the grasp settle).
};

/// A primitive of one arm: a window [t_begin_s, t_end_s] of the demonstration.
struct Primitive {
  PrimitiveKind kind = PrimitiveKind::kAct;
  double t_begin_s = 0.0;
  double t_end_s = 0.0;
  /// kAct: empty (the demo trajectory in the window is the motion).
  /// kStabilize / kRearrange: the recorded target EE poses, reached in order.
  std::vector<KeyPose> key_poses;
  /// kRearrange: the object that is moved (for reports); otherwise empty.
  std::string object;
};

/// The parameterization of a demonstration w.r.t. the bottleneck and time, tau(B, t).
struct TaskPlan {
  Paradigm paradigm = Paradigm::kActAct;
  /// The arm that carries the wrist camera and servos to the bottleneck.
  robot::Arm servo_arm = robot::Arm::kRight;
  /// Per arm, primitives in time order (index robot::Index(arm)). Both arms share the demo
  /// clock: windows that overlap run simultaneously, disjoint ones sequentially.
  std::array<std::vector<Primitive>, robot::kNumArms> primitives;

  /// Throws std::invalid_argument if the primitives do not fit the paradigm (e.g. Act-Act with a
  /// stabilize), windows overlap within an arm, or key poses are missing.
  void Validate() const;
};

}  // namespace odil::coordination
