#pragma once
// Test conditions (paper Section IV-B): how a test trial differs from the demonstration.
//   4dof   object yaw within ±60° and a planar offset (the task file's ranges), uniform
//          background;
//   4dof+  the same plus distractors, background changes and partial occlusion (not yet);
//   6dof+  tilt up to ±30° on a support, plus the 4dof+ changes (not yet).
// A placement is sampled from a seed (SplitMix64, so trial k is the same on every machine), and
// applied to a world at set-up time. The true test bottleneck X_RBt = dX_RO X_RB with
// dX_RO = X_RO_test X_RO_demo⁻¹ (paper Eq. 1) is what the evaluator measures errors against.

#include <cstdint>
#include <map>
#include <string>

#include "odil/geometry/pose.h"
#include "odil/sim/world.h"
#include "odil/tasks/task_spec.h"

namespace odil::tasks {

enum class Condition { k4Dof, k4DofPlus, k6DofPlus };
const char* ToString(Condition condition);
/// "4dof", "4dof+", "6dof+"; throws std::invalid_argument naming the value otherwise.
Condition ConditionFromString(const std::string& name);

struct TestPlacement {
  Condition condition = Condition::k4Dof;
  std::uint64_t seed = 0;
  double yaw_rad = 0.0;  ///< Rotation about the vertical through the task object's origin.
  Eigen::Vector2d offset_m = Eigen::Vector2d::Zero();  ///< Planar offset in R.
  /// The moved objects' poses in R (all of randomization.objects).
  std::map<std::string, geometry::Pose> X_RO;
};

/// Samples a placement of the task's randomized objects relative to their scene poses.
/// Throws std::invalid_argument for a condition that is not implemented yet (4dof+, 6dof+).
TestPlacement SampleTestPlacement(const TaskSpec& task, Condition condition, std::uint64_t seed);

/// Moves the placed objects (at rest) and lets them settle (set-up only).
void ApplyTestPlacement(sim::World& world, const TestPlacement& placement);

/// X_RBt = X_RO_test X_RO_demo⁻¹ X_RB: the bottleneck the servo should reach in the test.
geometry::Pose TrueTestBottleneck(const geometry::Pose& X_RO_demo, const geometry::Pose& X_RO_test,
                                  const geometry::Pose& X_RB);

}  // namespace odil::tasks
