// Stabilize / rearrange (docs/coordination.md "Planned motions"): each key pose in turn,
// reached by a planned motion or a straight line, then its gripper command and dwell, while
// the other arm holds still.
#include <algorithm>
#include <cmath>
#include <functional>
#include <sstream>

#include "adapter.h"
#include "odil/geometry/so3.h"
#include "odil/planning/totg.h"

namespace odil::coordination::internal {

// Stabilize / rearrange: the key poses in order, each reached by a planned or straight-line
// motion and followed by its gripper command and dwell, while the other arm holds still (the
// planner treats it as a static obstacle, so planned motions of the two arms never overlap).
bool Adapter::RunPlannedPrimitive(Arm arm, int index, const std::string& note) {
  Sync();
  const Primitive& p = plan_.primitives[robot::Index(arm)][index];
  ArmTimeline& line = timeline(arm);
  for (size_t k = 0; k < p.key_poses.size(); ++k) {
    const KeyPose& key = p.key_poses[k];
    const Pose X_RE_goal = KeyPoseTarget(key, dX_RO_);
    std::ostringstream what;
    what << ToString(p.kind) << (p.object.empty() ? "" : " " + p.object) << " (primitive " << index
         << "), key pose " << k << " ("
         << (key.frame == KeyPoseFrame::kObject ? "object frame, moved by dX_RO"
                                                : "robot frame, as demonstrated")
         << ")";
    const double t_begin = line.end_time_s();
    // A planned key pose's goal configuration must let the straight lines that follow it run
    // (look-ahead): the IK goal nearest the arm can put a joint where the next line drives it
    // onto its limit (uncover_scissor seed 10: joint 2, 5 mm into the line to the scissors).
    std::vector<Pose> lines_after;
    for (size_t n = k + 1; n < p.key_poses.size() && p.key_poses[n].linear; ++n) {
      lines_after.push_back(KeyPoseTarget(p.key_poses[n], dX_RO_));
    }
    bool moved = key.linear
                     ? MoveLinear(arm, X_RE_goal, p.t_begin_s, what.str())
                     : MovePlannedToPose(arm, X_RE_goal, p.t_begin_s, what.str(), lines_after);
    bool planned_instead = false;
    if (!moved && key.linear && k == 0 && options_.plan_refused_first_line) {
      // The primitive's first move starts wherever the arm was left (the servo arm at the test
      // bottleneck, on the branch the servo's differential IK ended on) and goes to a pose in
      // free space above the object (a pregrasp): the demo's straight line is not needed there,
      // and on the servo's branch it can cross a singularity (hang_pan 4dof seed 6: a 0.75 rad
      // step half-way). Planned instead, with the same look-ahead; the line's failure is the
      // one reported if planning fails too.
      const Failure line_failure = SavedFailure();
      moved = MovePlannedToPose(arm, X_RE_goal, p.t_begin_s, what.str(), lines_after);
      if (moved) {
        ClearFailure();
        planned_instead = true;
      } else {
        Fail(line_failure.status, line_failure.arm, line_failure.demo_t_s, line_failure.X_RE,
             line_failure.message + " (planned instead: " + result_.message + ")");
      }
    }
    if (!moved) return false;
    if (planned_instead) what << "; the straight line was refused, planned instead";
    Phase motion{
        arm,         p.kind,
        index,       key.linear && !planned_instead ? PhaseKind::kLinear : PhaseKind::kPlanned,
        t_begin,     line.end_time_s(),
        p.t_begin_s, p.t_end_s,
        1.0,         what.str() + (note.empty() ? "" : "; " + note)};
    AddPhase(motion);
    const double t_grip = line.end_time_s();
    line.CommandGripper(t_grip, key.gripper_opening_m, key.gripper_force_n);
    line.HoldUntil(t_grip + key.dwell_s);
    std::ostringstream grip;
    grip << "gripper to " << key.gripper_opening_m << " m, " << key.gripper_force_n << " N, dwell "
         << key.dwell_s << " s";
    AddPhase({arm, p.kind, index, PhaseKind::kGripper, t_grip, line.end_time_s(), p.t_begin_s,
              p.t_end_s, 1.0, grip.str()});
  }
  if (p.kind == PrimitiveKind::kStabilize) {
    // Held until the arm's next phase (or the end): through the other arm's acts.
    AddPhase({arm, p.kind, index, PhaseKind::kHold, line.end_time_s(), line.end_time_s(),
              p.t_begin_s, p.t_end_s, 1.0, "stabilize: hold still"});
    open_hold_[robot::Index(arm)] = static_cast<int>(result_.phases.size()) - 1;
  }
  Sync();
  return true;
}

bool Adapter::MovePlannedToPose(Arm arm, const Pose& X_RE_goal, double demo_t_s,
                                const std::string& what, const std::vector<Pose>& lines_after) {
  const ArmJoints& q_other = timeline(robot::Other(arm)).end_q();
  std::function<bool(const ArmJoints&)> lines_run;
  if (!lines_after.empty()) {
    lines_run = [&](const ArmJoints& q_goal) {
      ArmJoints q = q_goal;
      for (const Pose& X_RE_next : lines_after) {
        std::vector<Eigen::VectorXd> waypoints;
        TrackedStep failed;
        int failed_step = 0, steps = 0;
        if (!LinePath(arm, q, X_RE_next, &waypoints, &failed, &failed_step, &steps)) return false;
        q = waypoints.back();
      }
      return true;
    };
  }
  planning::PlanResult plan = context_.planner().PlanToPose(arm, timeline(arm).end_q(), X_RE_goal,
                                                            q_other, options_.planner, lines_run);
  if (!plan.ok() && lines_run) {
    // No goal lets the lines run: plan to the nearest goal anyway, and the line that fails
    // reports where and why.
    plan = context_.planner().PlanToPose(arm, timeline(arm).end_q(), X_RE_goal, q_other,
                                         options_.planner);
  }
  if (!plan.ok()) {
    return Fail(AdaptStatus::kPlanningFailed, arm, demo_t_s, X_RE_goal,
                ArmName(arm) + " arm " + what + " at " + Describe(X_RE_goal) + ": " +
                    planning::ToString(plan.status) + ": " + plan.message);
  }
  timeline(arm).AppendTrajectory(*plan.trajectory);
  return true;
}

bool Adapter::MovePlannedToJoints(Arm arm, const ArmJoints& q_goal, double demo_t_s,
                                  const std::string& what) {
  const ArmJoints& q_other = timeline(robot::Other(arm)).end_q();
  const planning::PlanResult plan = context_.planner().PlanToConfiguration(
      arm, timeline(arm).end_q(), q_goal, q_other, options_.planner);
  if (!plan.ok()) {
    const Pose X_RE_goal = model(arm).TcpPose(q_goal);
    return Fail(AdaptStatus::kPlanningFailed, arm, demo_t_s, X_RE_goal,
                ArmName(arm) + " arm " + what + " at " + Describe(X_RE_goal) + ": " +
                    planning::ToString(plan.status) + ": " + plan.message);
  }
  timeline(arm).AppendTrajectory(*plan.trajectory);
  return true;
}

// The IK waypoints of a straight Cartesian line (linear in translation, slerp in rotation)
// from q_start's TCP to the goal, each seeded from the previous one (LineSegment). On failure
// `failed` is the step that failed and *failed_step its index (1-based) of *steps.
bool Adapter::LinePath(Arm arm, const ArmJoints& q_start, const Pose& X_RE_goal,
                       std::vector<Eigen::VectorXd>* waypoints, TrackedStep* failed,
                       int* failed_step, int* steps) const {
  const Pose X_RE_start = model(arm).TcpPose(q_start);
  const double steps_for_translation =
      geometry::TranslationDistance(X_RE_start, X_RE_goal) / options_.linear_step_m;
  const double steps_for_rotation =
      geometry::RotationDistance(X_RE_start, X_RE_goal) / options_.linear_step_rad;
  *steps =
      std::max(1, static_cast<int>(std::ceil(std::max(steps_for_translation, steps_for_rotation))));
  waypoints->assign(1, q_start);
  // The other arm holds still meanwhile (RunPlannedPrimitive).
  const ArmJoints& q_other = timelines_[robot::Index(robot::Other(arm))].end_q();
  for (int i = 1; i <= *steps; ++i) {
    const Pose X_RE_from =
        geometry::Interpolate(X_RE_start, X_RE_goal, static_cast<double>(i - 1) / *steps);
    const Pose X_RE = geometry::Interpolate(X_RE_start, X_RE_goal, static_cast<double>(i) / *steps);
    const size_t first_new = waypoints->size();
    if (!LineSegment(arm, waypoints->back(), X_RE_from, X_RE, waypoints, failed)) {
      *failed_step = i;
      return false;
    }
    if (!options_.check_arm_collisions) continue;
    for (size_t k = first_new; k < waypoints->size(); ++k) {
      const ArmJoints q = (*waypoints)[k];
      const bool hit = arm == Arm::kLeft
                           ? ArmsTouch(q, q_other, &failed->pair, &failed->clearance_m)
                           : ArmsTouch(q_other, q, &failed->pair, &failed->clearance_m);
      if (hit) {
        failed->arms_collide = true;
        *failed_step = i;
        return false;
      }
    }
  }
  return true;
}

// One step of a straight line, X_RE_from (the TCP at q_previous) to X_RE_to, appended to
// waypoints. A step over the branch bound is divided in 2, 4, ... max_step_subdivision parts
// (each under the same bound) before it is refused: near a singularity a short stretch of the
// line needs fast joint motion, which division spreads over parts; a branch flip keeps its
// whole jump in one part. Last, the exact IK with restarts, accepted only within the bound.
bool Adapter::LineSegment(Arm arm, const ArmJoints& q_previous, const Pose& X_RE_from,
                          const Pose& X_RE_to, std::vector<Eigen::VectorXd>* waypoints,
                          TrackedStep* failed) const {
  const double bound_rad = options_.max_joint_step_rad;
  *failed = SolveStep(arm, q_previous, q_previous, X_RE_to, bound_rad);
  if (failed->within_bound) {
    waypoints->push_back(failed->solution.q);
    return true;
  }
  for (int parts = 2; parts <= options_.max_step_subdivision; parts *= 2) {
    std::vector<Eigen::VectorXd> sub_waypoints;
    ArmJoints q = q_previous;
    bool all_within = true;
    for (int k = 1; k <= parts && all_within; ++k) {
      const Pose X_RE = geometry::Interpolate(X_RE_from, X_RE_to, static_cast<double>(k) / parts);
      const TrackedStep part = SolveStep(arm, q, q, X_RE, bound_rad);
      all_within = part.within_bound;
      q = part.solution.q;
      sub_waypoints.push_back(q);
    }
    if (all_within) {
      waypoints->insert(waypoints->end(), sub_waypoints.begin(), sub_waypoints.end());
      return true;
    }
  }
  const kinematics::IkResult restarted = context_.ik(arm).Solve(X_RE_to, q_previous, options_.ik);
  if (restarted.ok() && MaxAbs(restarted.q - q_previous) <= bound_rad) {
    waypoints->push_back(restarted.q);
    return true;
  }
  return false;
}

// A straight line from the arm's TCP to the goal (LinePath), timed by TOTG.
bool Adapter::MoveLinear(Arm arm, const Pose& X_RE_goal, double demo_t_s, const std::string& what) {
  const kinematics::ArmModel& arm_model = model(arm);
  std::vector<Eigen::VectorXd> waypoints;
  TrackedStep failed;
  int failed_step = 0, steps = 0;
  if (!LinePath(arm, timeline(arm).end_q(), X_RE_goal, &waypoints, &failed, &failed_step, &steps)) {
    const Pose X_RE = geometry::Interpolate(arm_model.TcpPose(timeline(arm).end_q()), X_RE_goal,
                                            static_cast<double>(failed_step) / steps);
    std::ostringstream os;
    os << ArmName(arm) << " arm " << what << ": straight line, step " << failed_step << "/"
       << steps;
    if (failed.arms_collide) {
      os << " at " << Describe(X_RE) << ": the arms would collide (" << failed.pair.a << " and "
         << failed.pair.b << " " << Clearance(failed.clearance_m)
         << ", the other arm holding still)";
      return Fail(AdaptStatus::kArmCollision, arm, demo_t_s, X_RE, os.str());
    }
    if (!failed.solution.ok()) {
      os << " at " << Describe(X_RE) << ": IK " << kinematics::ToString(failed.solution.status)
         << ": " << failed.solution.message;
      return Fail(AdaptStatus::kIkFailed, arm, demo_t_s, X_RE, os.str());
    }
    os << " needs a joint step of " << failed.step_rad << " rad (bound " << failed.bound_rad
       << " rad, also divided in up to " << options_.max_step_subdivision
       << " parts): the line leaves the IK branch";
    return Fail(AdaptStatus::kBranchJump, arm, demo_t_s, X_RE, os.str());
  }
  const planning::TotgResult timed = planning::ComputeTimeOptimalTrajectory(
      waypoints, options_.planner.velocity_scale * arm_model.max_velocity(),
      options_.planner.acceleration_scale * arm_model.max_acceleration(), options_.planner.totg);
  if (!timed.ok()) {
    return Fail(AdaptStatus::kTimeParametrizationFailed, arm, demo_t_s, X_RE_goal,
                ArmName(arm) + " arm " + what + ": TOTG: " + timed.message);
  }
  timeline(arm).AppendTrajectory(*timed.trajectory);
  return true;
}

}  // namespace odil::coordination::internal
