// The arms keeping clear of each other in acts (docs/coordination.md "The arms keep clear of
// each other"): self-motion away from the other arm, and the check of what still collides.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>
#include <utility>

#include "adapter.h"
#include "odil/geometry/so3.h"

namespace odil::coordination::internal {
namespace {

// The arms touch where their links (the collision model's shapes without the padding) come
// closer than this: about the controller's kinematic model error at the TCP in the realistic
// world (~1.2 mm, docs/reality-gap.md), rounded up. The padding is a margin for planned
// motions; counted here it would refuse what the demonstration itself did (the arms passing
// 8 mm apart).
constexpr double kArmsTouchM = 0.002;

}  // namespace

// Joints along adapted waypoints at demo time t, linear between them (as the output
// interpolates them); before the first, the first (where the approach left the arm), after the
// last, the last.
ArmJoints WaypointsAt(const std::vector<TimedJoints>& waypoints, double demo_t_s) {
  if (demo_t_s <= waypoints.front().demo_t_s) return waypoints.front().q_rad;
  if (demo_t_s >= waypoints.back().demo_t_s) return waypoints.back().q_rad;
  const auto after =
      std::upper_bound(waypoints.begin(), waypoints.end(), demo_t_s,
                       [](double t, const TimedJoints& w) { return t < w.demo_t_s; });
  const TimedJoints& a = *(after - 1);
  const TimedJoints& b = *after;
  const double alpha = (demo_t_s - a.demo_t_s) / (b.demo_t_s - a.demo_t_s);
  return a.q_rad + alpha * (b.q_rad - a.q_rad);
}

// True if the arm's TCP is already at the span's first adapted pose (the servo arm at the test
// bottleneck): its act then starts from its own joints (AdaptCartesian).
bool Adapter::AtFirstActPose(const ActSpan& span) const {
  const ArmJoints& q_now = timelines_[robot::Index(span.arm)].end_q();
  const Pose X_RE_now = model(span.arm).TcpPose(q_now);
  const Pose X_RE_first =
      dX_RO_ * model(span.arm).TcpPose(DemoJointsAt(demo_, span.arm, span.t_begin_s));
  return geometry::TranslationDistance(X_RE_now, X_RE_first) < options_.at_pose_tolerance_m &&
         geometry::RotationDistance(X_RE_now, X_RE_first) < options_.at_pose_tolerance_rad;
}

// The order a block's spans are adapted in: the span adapted second keeps clear of the first
// (KeepClear), so the one that can change least goes first: a joint replay (the demo's joints,
// as recorded), then an arm already at its first pose (the servo arm keeps its branch), then
// the rest in the block's order.
std::vector<size_t> Adapter::AdaptationOrder(const ActBlock& block) const {
  std::vector<size_t> order(block.spans.size());
  std::vector<int> rank(block.spans.size());
  for (size_t s = 0; s < block.spans.size(); ++s) {
    order[s] = s;
    rank[s] = block.spans[s].replay ? 0 : AtFirstActPose(block.spans[s]) ? 1 : 2;
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return rank[a] < rank[b]; });
  return order;
}

// Padded distance between the two arms, `arm` at q and the other at q_other.
double Adapter::ArmsDistance(Arm arm, const ArmJoints& q, const ArmJoints& q_other) const {
  const planning::CollisionModel& collision = context_.collision_model();
  return arm == Arm::kLeft ? collision.ArmsDistance(q, q_other)
                           : collision.ArmsDistance(q_other, q);
}

// An act waypoint q (its TCP at X_RE) moved along the arm's self-motion until the arm is
// arm_clearance_m from the other arm at q_other: steps along the distance's gradient projected
// onto the null space of the TCP Jacobian, each followed by the exact IK from there (which
// removes the step's first-order drift off X_RE), while the distance grows and the waypoint
// stays within bound_rad (max over joints) of q_previous. Where the self-motion cannot reach
// the clearance (a joint limit, the bound), the best waypoint found is kept; CheckArmsApart
// then decides whether the arms still meet.
ArmJoints Adapter::KeepClear(Arm arm, const ArmJoints& q, const ArmJoints& q_other,
                             const Pose& X_RE, const ArmJoints& q_previous,
                             double bound_rad) const {
  const double clearance_m = options_.arm_clearance_m;
  if (clearance_m <= 0.0) return q;
  double distance_m = ArmsDistance(arm, q, q_other);
  if (distance_m >= clearance_m) return q;
  // Forward differences: distances change smoothly at this scale (capsules and boxes), and
  // 1e-4 rad moves a link point by at most ~0.05 mm.
  constexpr double kGradientStepRad = 1e-4;
  constexpr int kIterations = 6;
  const kinematics::ArmModel& arm_model = model(arm);
  kinematics::IkOptions local = options_.ik;
  local.max_restarts = 0;
  ArmJoints best = q;
  for (int k = 0; k < kIterations && distance_m < clearance_m; ++k) {
    ArmJoints gradient;
    for (int j = 0; j < robot::kArmDof; ++j) {
      ArmJoints q_j = best;
      q_j[j] += kGradientStepRad;
      gradient[j] = (ArmsDistance(arm, q_j, q_other) - distance_m) / kGradientStepRad;
    }
    const ArmJoints self_motion = DampedJacobian(arm_model.Jacobian(best)).NullSpace(gradient);
    const double rate = gradient.dot(self_motion);  // d(distance)/d(step) along self_motion.
    if (!(rate > 1e-9)) break;
    const ArmJoints step =
        DampedJacobian::Limited(((clearance_m - distance_m) / rate) * self_motion);
    const kinematics::IkResult solved =
        context_.ik(arm).Solve(X_RE, arm_model.ClampToLimits(best + step), local);
    if (!solved.ok() || MaxAbs(solved.q - q_previous) > bound_rad) break;
    const double solved_distance_m = ArmsDistance(arm, solved.q, q_other);
    if (solved_distance_m <= distance_m) break;
    best = solved.q;
    distance_m = solved_distance_m;
  }
  return best;
}

// The block's acts on their one clock (the time scale is the same for both arms, so demo time
// orders them), checked for contact between the arms at planner.check_resolution_rad of joint
// motion; an arm without an act in the block holds where it is.
bool Adapter::CheckArmsApart(const ActBlock& block, const std::vector<size_t>& order,
                             const std::vector<std::vector<TimedJoints>>& adapted) {
  std::array<OtherArmPath, robot::kNumArms> path = {OtherArmPath(timelines_[0].end_q()),
                                                    OtherArmPath(timelines_[1].end_q())};
  std::vector<double> times = {block.t_begin_s, block.t_end_s};
  for (size_t s = 0; s < block.spans.size(); ++s) {
    path[robot::Index(block.spans[s].arm)] = OtherArmPath(&adapted[s]);
    for (const TimedJoints& w : adapted[s]) times.push_back(w.demo_t_s);
  }
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end(),
                          [](double a, double b) { return b - a < kSameTimeS; }),
              times.end());
  const double resolution_rad = options_.planner.check_resolution_rad;
  ArmJoints q_left = path[0].At(times.front()), q_right = path[1].At(times.front());
  for (size_t i = 0; i < times.size(); ++i) {
    const ArmJoints q_left_to = path[0].At(times[i]), q_right_to = path[1].At(times[i]);
    const double largest = std::max(MaxAbs(q_left_to - q_left), MaxAbs(q_right_to - q_right));
    const int parts = std::max(1, static_cast<int>(std::ceil(largest / resolution_rad)));
    const double t_from = i == 0 ? times[0] : times[i - 1];
    for (int k = 1; k <= parts; ++k) {
      const double alpha = static_cast<double>(k) / parts;
      const ArmJoints ql = q_left + alpha * (q_left_to - q_left);
      const ArmJoints qr = q_right + alpha * (q_right_to - q_right);
      planning::CollisionPair pair;
      double clearance_m = 0.0;
      if (!ArmsTouch(ql, qr, &pair, &clearance_m)) continue;
      const double t = t_from + alpha * (times[i] - t_from);
      // Reported for the arm that adapted last (it tried to keep clear), or the one acting.
      const Arm arm = block.spans[order.back()].arm;
      std::ostringstream os;
      os << "the arms would collide in the acts of demo [" << block.t_begin_s << ", "
         << block.t_end_s << "] s at demo t = " << t << " s: " << pair.a << " and " << pair.b << " "
         << Clearance(clearance_m);
      if (options_.arm_clearance_m > 0.0) {
        os << " (the " << ArmName(arm) << " arm's self-motion kept " << options_.arm_clearance_m
           << " m clear where it could)";
      } else {
        os << " (no avoidance: arm_clearance_m is 0)";
      }
      return Fail(AdaptStatus::kArmCollision, arm, t,
                  model(arm).TcpPose(arm == Arm::kLeft ? ql : qr), os.str());
    }
    q_left = q_left_to;
    q_right = q_right_to;
  }
  return true;
}

// True if a left-arm and a right-arm link come within kArmsTouchM of each other (the padded
// shapes' distance plus both paddings: exact for the capsules, about it for the boxes). The
// padded shapes' overlap test goes first: it is cheaper, and without it nothing touches.
bool Adapter::ArmsTouch(const ArmJoints& q_left, const ArmJoints& q_right,
                        planning::CollisionPair* pair, double* clearance_m) const {
  const planning::CollisionModel& collision = context_.collision_model();
  if (!collision.ArmsCollide(q_left, q_right)) return false;
  *clearance_m = collision.ArmsDistance(q_left, q_right, pair) + 2.0 * collision.padding_m();
  return *clearance_m < kArmsTouchM;
}

// Both arms act in the block and the arms still meet (CheckArmsApart failed): the arm adapted
// first (the servo arm, say) is adapted again keeping clear of the other's path, so that both
// elbows give way, and the block is checked again. The first check's failure is the one
// reported, with a note, if that does not separate them.
bool Adapter::ClearOfEachOther(const ActBlock& block, const std::vector<size_t>& order,
                               std::vector<std::vector<TimedJoints>>* adapted) {
  if (order.size() < 2 || options_.arm_clearance_m <= 0.0) return false;
  const size_t first = order.front();
  const ActSpan& span = block.spans[first];
  if (span.replay) return false;  // The demo's joints, as recorded: nothing to give.
  const Failure collision = SavedFailure();
  const OtherArmPath other(&(*adapted)[order.back()]);
  std::vector<TimedJoints> again;
  if (AdaptSpan(span, &other, &again)) {
    std::vector<TimedJoints> before = std::exchange((*adapted)[first], std::move(again));
    if (CheckArmsApart(block, order, *adapted)) {
      ClearFailure();
      return true;
    }
    (*adapted)[first] = std::move(before);
  }
  return Fail(
      collision.status, collision.arm, collision.demo_t_s, collision.X_RE,
      collision.message + "; the same with the " + ArmName(span.arm) + " arm also keeping clear");
}

}  // namespace odil::coordination::internal
