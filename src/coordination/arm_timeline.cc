#include "odil/coordination/arm_timeline.h"

#include <algorithm>
#include <utility>

#include "odil/geometry/check.h"

namespace odil::coordination {
namespace {

// Continuity between appended pieces is exact by construction (each piece starts where the
// previous ended); this only absorbs round-off of TOTG's endpoint evaluation.
constexpr double kContinuityToleranceRad = 1e-9;

}  // namespace

ArmTimeline::ArmTimeline(const robot::ArmJoints& q_start, double opening_m, double force_n)
    : start_q_(q_start), end_q_(q_start) {
  gripper_.push_back({0.0, opening_m, force_n});
}

void ArmTimeline::HoldUntil(double t_s) {
  if (t_s <= end_time_s_) return;
  Piece hold;
  hold.t_begin_s = end_time_s_;
  hold.t_end_s = t_s;
  hold.t_s = {end_time_s_};
  hold.q = {end_q_};
  pieces_.push_back(std::move(hold));
  end_time_s_ = t_s;
}

void ArmTimeline::AppendTrajectory(planning::Trajectory trajectory) {
  const robot::ArmJoints q_first = trajectory.position(0.0);
  ODIL_CHECK((q_first - end_q_).cwiseAbs().maxCoeff() < kContinuityToleranceRad,
             "appended trajectory does not start where the arm is");
  if (trajectory.duration() <= 0.0) return;  // Start = goal: nothing to move.
  Piece piece;
  piece.t_begin_s = end_time_s_;
  piece.t_end_s = end_time_s_ + trajectory.duration();
  end_q_ = trajectory.position(trajectory.duration());
  end_time_s_ = piece.t_end_s;
  piece.trajectory = std::move(trajectory);
  pieces_.push_back(std::move(piece));
}

void ArmTimeline::AppendWaypoints(const std::vector<double>& t_s,
                                  const std::vector<robot::ArmJoints>& q) {
  ODIL_CHECK(!t_s.empty() && t_s.size() == q.size(), "waypoint times and joints differ in size");
  ODIL_CHECK(t_s.front() >= end_time_s_, "waypoints start before the end of the timeline");
  ODIL_CHECK((q.front() - end_q_).cwiseAbs().maxCoeff() < kContinuityToleranceRad,
             "waypoints do not start where the arm is");
  for (size_t i = 1; i < t_s.size(); ++i) {
    ODIL_CHECK(t_s[i] > t_s[i - 1], "waypoint times are not strictly increasing");
  }
  HoldUntil(t_s.front());
  Piece piece;
  piece.t_begin_s = t_s.front();
  piece.t_end_s = t_s.back();
  piece.t_s = t_s;
  piece.q = q;
  end_q_ = q.back();
  end_time_s_ = t_s.back();
  pieces_.push_back(std::move(piece));
}

void ArmTimeline::CommandGripper(double t_s, double opening_m, double force_n) {
  ODIL_CHECK(t_s >= gripper_.back().t_s, "gripper commands must be issued in time order");
  if (t_s == gripper_.back().t_s) {
    gripper_.back() = {t_s, opening_m, force_n};  // The later command at the same instant wins.
  } else {
    gripper_.push_back({t_s, opening_m, force_n});
  }
}

robot::ArmJoints ArmTimeline::Position(double t_s) const {
  // Every timeline starts at rest at start_q_ at t = 0 (the first piece begins there).
  if (pieces_.empty() || t_s <= 0.0) return start_q_;
  if (t_s >= end_time_s_) return end_q_;
  // The last piece that begins at or before t_s.
  auto it = std::upper_bound(pieces_.begin(), pieces_.end(), t_s,
                             [](double t, const Piece& p) { return t < p.t_begin_s; });
  const Piece& piece = *(it - 1);
  if (piece.trajectory) return piece.trajectory->position(t_s - piece.t_begin_s);
  if (piece.t_s.size() == 1 || t_s >= piece.t_s.back()) return piece.q.back();
  const size_t k = static_cast<size_t>(std::upper_bound(piece.t_s.begin(), piece.t_s.end(), t_s) -
                                       piece.t_s.begin());
  // piece.t_s[k - 1] <= t_s < piece.t_s[k]: linear in joint space between the two waypoints.
  const double alpha = (t_s - piece.t_s[k - 1]) / (piece.t_s[k] - piece.t_s[k - 1]);
  return piece.q[k - 1] + alpha * (piece.q[k] - piece.q[k - 1]);
}

const ArmTimeline::GripperCommand& ArmTimeline::GripperAt(double t_s) const {
  auto it = std::upper_bound(gripper_.begin(), gripper_.end(), t_s,
                             [](double t, const GripperCommand& c) { return t < c.t_s; });
  return it == gripper_.begin() ? gripper_.front() : *(it - 1);
}

double ArmTimeline::GripperOpening(double t_s) const { return GripperAt(t_s).opening_m; }
double ArmTimeline::GripperForce(double t_s) const { return GripperAt(t_s).force_n; }

}  // namespace odil::coordination
