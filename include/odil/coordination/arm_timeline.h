#pragma once
// The motion of one arm on the output clock of trajectory adaptation, built by appending
// pieces in time order: holds, TOTG trajectories (planned and straight-line moves) and
// waypoint lists interpolated linearly in joint space (adapted acts). Gripper commands are
// sample-and-hold events. Adapt keeps one per arm and samples both on one clock.

#include <optional>
#include <vector>

#include "odil/planning/totg.h"
#include "odil/robot/types.h"

namespace odil::coordination {

class ArmTimeline {
 public:
  /// At rest at q_start from t = 0, with the gripper commanded to (opening_m, force_n).
  ArmTimeline(const robot::ArmJoints& q_start, double opening_m, double force_n);

  /// Time (s) up to which the motion is defined; after it the arm rests at end_q().
  double end_time_s() const { return end_time_s_; }
  const robot::ArmJoints& end_q() const { return end_q_; }

  /// Rests at end_q() until t_s (no-op if t_s <= end_time_s()).
  void HoldUntil(double t_s);
  /// Appends `trajectory` from end_time_s(). It must start at end_q() (a programmer's bug
  /// otherwise: ODIL_CHECK); its last position becomes end_q().
  void AppendTrajectory(planning::Trajectory trajectory);
  /// Appends waypoints (t_s strictly increasing, the first at or after end_time_s() and at
  /// end_q(); ODIL_CHECK). The arm rests until the first and moves linearly between them.
  void AppendWaypoints(const std::vector<double>& t_s, const std::vector<robot::ArmJoints>& q);
  /// From t_s on (t_s >= the previous command's time; ODIL_CHECK) the gripper is commanded to
  /// (opening_m, force_n).
  void CommandGripper(double t_s, double opening_m, double force_n);

  /// Joint positions at t_s: the first configuration before 0, end_q() after end_time_s().
  robot::ArmJoints Position(double t_s) const;
  /// The gripper command in force at t_s (the last one issued at or before it).
  double GripperOpening(double t_s) const;
  double GripperForce(double t_s) const;

 private:
  struct Piece {
    double t_begin_s = 0.0;
    double t_end_s = 0.0;
    std::optional<planning::Trajectory> trajectory;  // Set: TOTG piece, evaluated at t - t0.
    std::vector<double> t_s;                         // Otherwise: waypoints (size 1 = hold).
    std::vector<robot::ArmJoints> q;
  };
  struct GripperCommand {
    double t_s;
    double opening_m;
    double force_n;
  };
  const GripperCommand& GripperAt(double t_s) const;

  std::vector<Piece> pieces_;
  std::vector<GripperCommand> gripper_;
  robot::ArmJoints start_q_;
  robot::ArmJoints end_q_;
  double end_time_s_ = 0.0;
};

}  // namespace odil::coordination
