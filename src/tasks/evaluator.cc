#include "odil/tasks/evaluator.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace odil::tasks {

using geometry::Pose;

namespace {

Eigen::Vector3d PointInRobot(const sim::World& world, const ObjectPoint& point) {
  return world.ObjectPose(point.object) * point.p_OQ;
}

std::string Format(double value) {
  std::ostringstream s;
  s.precision(4);
  s << value;
  return s.str();
}

std::string Millimetres(double m) {
  return m < 0.01 ? Format(m * 1000.0) : std::to_string(static_cast<int>(std::lround(m * 1000.0)));
}

std::string LostText(const HeldObject& hold, double slip_m, const std::string& during,
                     const sim::World& world) {
  return hold.object + " dropped by the " + robot::ToString(hold.arm) + " gripper " + during +
         " (t = " + Format(world.time_s()) + " s): it is " + Millimetres(slip_m) +
         " mm from where the gripper held it (holds max_slip " + Millimetres(hold.max_slip_m) +
         " mm)";
}

// The object's pose when the trial began (a from_start condition).
const Pose& StartPose(const SuccessCondition& c, const StartPoses* start) {
  if (start != nullptr) {
    const auto it = start->find(c.a.object);
    if (it != start->end()) return it->second;
  }
  throw std::invalid_argument("condition " + c.label + " is measured from the start pose of '" +
                              c.a.object + "', which was not recorded (tasks::RecordStartPoses)");
}

Measurement Measure(const sim::World& world, const SuccessCondition& c,
                    const StartPoses* start) {
  Measurement m;
  m.label = c.label;
  switch (c.kind) {
    case ConditionKind::kAbove: {
      const double z_start_m = c.from_start ? (StartPose(c, start) * c.a.p_OQ).z() : 0.0;
      m.value = PointInRobot(world, c.a).z() - z_start_m;
      m.threshold = c.height_m;
      m.unit = "m";
      m.ok = m.value >= m.threshold;
      m.detail = std::string(c.from_start ? "raised " : "height ") + Format(m.value) +
                 " m, needs >= " + Format(m.threshold) + " m";
      break;
    }
    case ConditionKind::kUpright: {
      const Eigen::Vector3d z_R =
          world.ObjectPose(c.a.object).rotation() * Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d reference_R = c.from_start
                                              ? StartPose(c, start).rotation() * Eigen::Vector3d::UnitZ()
                                              : Eigen::Vector3d::UnitZ();
      m.value = std::acos(std::clamp(z_R.dot(reference_R), -1.0, 1.0));
      m.threshold = c.max_tilt_rad;
      m.unit = "rad";
      m.ok = m.value <= m.threshold;
      m.detail = std::string(c.from_start ? "tilted " : "tilt ") +
                 Format(m.value * 180.0 / M_PI) + " deg" + (c.from_start ? " from the start" : "") +
                 ", allowed " + Format(m.threshold * 180.0 / M_PI) + " deg";
      break;
    }
    case ConditionKind::kInside: {
      const Eigen::Vector3d p_GQ =
          world.ObjectPose(c.region_object).inverse() * PointInRobot(world, c.a);
      // Distance outside the box along the worst axis (0 when inside).
      const Eigen::Vector3d below = (c.region_min - p_GQ).cwiseMax(0.0);
      const Eigen::Vector3d above = (p_GQ - c.region_max).cwiseMax(0.0);
      m.value = below.cwiseMax(above).maxCoeff();
      m.threshold = 0.0;
      m.unit = "m";
      m.ok = m.value <= 0.0;
      std::ostringstream s;
      s.precision(4);
      s << "point at (" << p_GQ.x() << ", " << p_GQ.y() << ", " << p_GQ.z() << ") m in "
        << c.region_object << ", " << m.value << " m outside the region";
      m.detail = s.str();
      break;
    }
    case ConditionKind::kNear:
    case ConditionKind::kApart: {
      m.value = (PointInRobot(world, c.a) - PointInRobot(world, c.b)).norm();
      m.threshold = c.distance_m;
      m.unit = "m";
      const bool near = c.kind == ConditionKind::kNear;
      m.ok = near ? m.value <= m.threshold : m.value >= m.threshold;
      m.detail = "distance " + Format(m.value) + " m, needs " + (near ? "<= " : ">= ") +
                 Format(m.threshold) + " m";
      break;
    }
  }
  return m;
}

}  // namespace

StartPoses RecordStartPoses(const sim::World& world, const SuccessSpec& success) {
  StartPoses start;
  for (const SuccessCondition& c : success.all) {
    if (c.from_start) start.emplace(c.a.object, world.ObjectPose(c.a.object));
  }
  return start;
}

ConditionCheck CheckConditions(const sim::World& world, const SuccessSpec& success,
                               const StartPoses* start) {
  ConditionCheck check;
  check.ok = true;
  for (const SuccessCondition& c : success.all) {
    check.measurements.push_back(Measure(world, c, start));
    const Measurement& m = check.measurements.back();
    if (!m.ok && check.ok) {
      check.ok = false;
      check.reason = m.label + ": " + m.detail;
    }
  }
  return check;
}

Outcome Evaluate(sim::World& world, const TaskSpec& task, const StartPoses* start) {
  const double period_s = world.options().control_period_s;
  const int checks =
      std::max(0, static_cast<int>(std::ceil(task.success.hold_s / period_s - 1e-9)));
  Outcome out;
  for (int k = 0;; ++k) {
    const ConditionCheck check = CheckConditions(world, task.success, start);
    out.measurements = check.measurements;
    if (!check.ok) {
      out.success = false;
      out.held_s = k * period_s;
      out.reason = check.reason + (k > 0 ? " (after holding " + Format(out.held_s) + " s)" : "");
      return out;
    }
    if (k == checks) break;
    world.AdvanceControlPeriod();
  }
  out.success = true;
  out.held_s = checks * period_s;
  return out;
}

HoldWatch::HoldWatch(const sim::World& world, const TaskSpec& task) {
  for (const HeldObject& hold : task.holds) {
    const geometry::Pose X_EO =
        world.TcpPoseInRobot(hold.arm).inverse() * world.ObjectPose(hold.object);
    held_.push_back({hold, X_EO, world.gripper_target_opening_m(hold.arm), false});
    // The set-up's grasp must have held it near where the task placed it in the hand. Closing
    // pads centre the object within the grasp's play (0.87 mm for insert_pencil's pencil), so
    // this check allows at least kSetUpPlayM whatever max_slip is.
    constexpr double kSetUpPlayM = 0.01;
    for (const InitialGrasp& g : task.initial_grasps) {
      const double slip_m = (X_EO.translation() - g.X_EO.translation()).norm();
      if (g.arm != hold.arm || g.object != hold.object ||
          slip_m <= std::max(hold.max_slip_m, kSetUpPlayM)) {
        continue;
      }
      if (lost_.empty()) lost_ = LostText(hold, slip_m, "before the trial started", world);
    }
  }
}

const std::string& HoldWatch::Check(const sim::World& world, const std::string& during) {
  // 1 mm wider than at the start is a release, not command noise.
  constexpr double kReleaseMarginM = 0.001;
  if (!lost_.empty()) return lost_;
  for (Held& h : held_) {
    if (h.released) continue;
    if (world.gripper_target_opening_m(h.hold.arm) > h.opening_start_m + kReleaseMarginM) {
      h.released = true;
      continue;
    }
    const geometry::Pose X_EO =
        world.TcpPoseInRobot(h.hold.arm).inverse() * world.ObjectPose(h.hold.object);
    const double slip_m = (X_EO.translation() - h.X_EO_start.translation()).norm();
    if (slip_m > h.hold.max_slip_m) {
      lost_ = LostText(h.hold, slip_m, during, world);
      return lost_;
    }
  }
  return lost_;
}

}  // namespace odil::tasks
