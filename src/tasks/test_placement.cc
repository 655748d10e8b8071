#include "odil/tasks/test_placement.h"

#include <cmath>
#include <stdexcept>

#include "odil/geometry/so3.h"

namespace odil::tasks {

using geometry::Pose;

const char* ToString(Condition condition) {
  switch (condition) {
    case Condition::k4Dof:
      return "4dof";
    case Condition::k4DofPlus:
      return "4dof+";
    case Condition::k6DofPlus:
      return "6dof+";
  }
  return "?";
}

Condition ConditionFromString(const std::string& name) {
  for (Condition c : {Condition::k4Dof, Condition::k4DofPlus, Condition::k6DofPlus}) {
    if (name == ToString(c)) return c;
  }
  throw std::invalid_argument("unknown test condition '" + name +
                              "' (expected 4dof, 4dof+ or 6dof+)");
}

namespace {

// SplitMix64 (Steele, Lea & Flood 2014): the same stream on every machine and standard library
// (std::uniform_real_distribution is not specified bit-exactly), so trial k is reproducible.
struct SplitMix64 {
  std::uint64_t state;
  std::uint64_t Next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [-range, range].
  double Symmetric(double range) {
    const double u = static_cast<double>(Next() >> 11) * 0x1.0p-53;  // [0, 1)
    return range * (2.0 * u - 1.0);
  }
};

}  // namespace

TestPlacement SampleTestPlacement(const TaskSpec& task, Condition condition, std::uint64_t seed) {
  if (condition != Condition::k4Dof) {
    throw std::invalid_argument(std::string("test condition ") + ToString(condition) +
                                " is not implemented yet (only 4dof)");
  }
  TestPlacement p;
  p.condition = condition;
  p.seed = seed;
  SplitMix64 rng{seed};
  p.yaw_rad = rng.Symmetric(task.randomization.yaw_range_rad);
  p.offset_m.x() = rng.Symmetric(task.randomization.offset_range_m.x());
  p.offset_m.y() = rng.Symmetric(task.randomization.offset_range_m.y());

  const auto pivot_index = task.scene.FindObject(task.task_object);
  if (!pivot_index) throw std::invalid_argument("task object not in the task's scene");
  const Eigen::Vector3d p_R_pivot = task.scene.objects[*pivot_index].X_RO.translation();
  const Eigen::Matrix3d R_yaw =
      geometry::ExpSO3(Eigen::Vector3d(0.0, 0.0, p.yaw_rad)).toRotationMatrix();
  // The moved objects turn together about the vertical through the task object's origin, then
  // shift in the table plane.
  const Pose X_R_motion =
      Pose::FromTranslation(p_R_pivot + Eigen::Vector3d(p.offset_m.x(), p.offset_m.y(), 0.0)) *
      Pose(R_yaw, Eigen::Vector3d::Zero()) * Pose::FromTranslation(-p_R_pivot);
  for (const std::string& name : task.randomization.objects) {
    const auto index = task.scene.FindObject(name);
    if (!index) throw std::invalid_argument("randomized object '" + name + "' not in the scene");
    p.X_RO[name] = X_R_motion * task.scene.objects[*index].X_RO;
  }
  return p;
}

void ApplyTestPlacement(sim::World& world, const TestPlacement& placement) {
  // Contacts between the placed objects and the table reach equilibrium in well under 0.3 s.
  constexpr double kSettleS = 0.3;
  for (const auto& [name, X_RO] : placement.X_RO) world.SetObjectPose(name, X_RO);
  world.Advance(kSettleS);
}

Pose TrueTestBottleneck(const Pose& X_RO_demo, const Pose& X_RO_test, const Pose& X_RB) {
  const Pose dX_RO = X_RO_test * X_RO_demo.inverse();  // Eq. 1.
  return dX_RO * X_RB;
}

}  // namespace odil::tasks
