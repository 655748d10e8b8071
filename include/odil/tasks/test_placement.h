#pragma once
// Test conditions (paper Section IV-B): how a test trial differs from the demonstration.
//   4dof   object yaw within ±60° and a planar offset (the task file's ranges), uniform
//          background;
//   4dof+  the same plus distractors (one of them the task object's own shape with another
//          print), a different table and backdrop, other lighting, and an occluder that hides
//          part of the task object from the global camera;
//   6dof+  the 4dof+ changes plus a tilt of up to 30° about R's x and y, the object lying on a
//          tilted support (a static box), and 6-DoF control.
// A placement is sampled from a seed (SplitMix64, so trial k is the same on every machine);
// MakeTestWorld builds the test scene and arranges it at set-up time (docs/tasks.md,
// "Test conditions"). The true test bottleneck X_RBt = dX_RO X_RB with
// dX_RO = X_RO_test X_RO_demo⁻¹ (paper Eq. 1) is what the evaluator measures errors against.

#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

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
  /// The rigid motion that moved them: X_RO[name] = X_R_motion * (its scene pose).
  geometry::Pose X_R_motion = geometry::Pose::Identity();

  // --- 4dof+ and 6dof+ -------------------------------------------------------------------
  /// Tilt (6dof+): rotation about R's x then y through the task object's origin (rad).
  Eigen::Vector2d tilt_rad = Eigen::Vector2d::Zero();
  /// The test scene: the task's, with the condition's table, backdrop, lights, distractors,
  /// occluder and support. For 4dof it is the task's scene unchanged.
  sim::SceneDescription scene;
  /// Names of the added objects in `scene` (empty for 4dof).
  std::vector<std::string> distractors;  ///< The first is the similar-looking one, if placed.
  std::string occluder;                  ///< "" if none.
  std::string support;                   ///< "" if none (4dof, 4dof+).
  /// The share of the task object's camera-facing surface the occluder hides from the global
  /// camera, as estimated when it was placed (0 if none could be placed).
  double occluded_fraction = 0.0;
  /// Filled by MakeTestWorld: where the distractors and the occluder settled.
  std::map<std::string, geometry::Pose> X_R_clutter;
  /// Why something the condition asks for is missing ("" if all placed).
  std::string note;
};

/// Ranges of the 4dof+ / 6dof+ changes (documented in docs/tasks.md).
struct ClutterOptions {
  int num_distractors = 3;              ///< Including the similar-looking one.
  double min_gap_m = 0.03;              ///< Between the bounding circles of objects on the table.
  double occluded_min = 0.15;           ///< Share of the object's global pixels to hide.
  double occluded_max = 0.45;
  double max_tilt_rad = 30.0 * M_PI / 180.0;
  /// Smallest top face of the tilt support (x, y); it grows to the object's extent + 4 cm.
  Eigen::Vector2d support_size_m{0.2, 0.2};
  double light_scale_min = 0.6;         ///< Diffuse intensity factor range.
  double light_scale_max = 1.3;
};

/// Samples a placement of the task's randomized objects relative to their scene poses, and for
/// 4dof+ / 6dof+ the test scene's changes.
TestPlacement SampleTestPlacement(const TaskSpec& task, Condition condition, std::uint64_t seed,
                                  const ClutterOptions& clutter = {});

/// Moves the placed objects (at rest) and lets them settle (set-up only).
void ApplyTestPlacement(sim::World& world, const TestPlacement& placement);

/// The world of a test trial: placement.scene, made ready as MakeWorld does (objects settled,
/// initial grasps), then the placement applied and, for 4dof+ / 6dof+, the distractors and the
/// clutter in place. `*X_RO_demo` receives the task object's pose as the demonstration's world
/// had it (the evaluator's reference). Fills placement->X_R_clutter.
std::unique_ptr<sim::World> MakeTestWorld(const TaskSpec& task, TestPlacement* placement,
                                          const sim::WorldOptions& options,
                                          geometry::Pose* X_RO_demo,
                                          const ClutterOptions& clutter = {});

/// X_RBt = X_RO_test X_RO_demo⁻¹ X_RB: the bottleneck the servo should reach in the test.
geometry::Pose TrueTestBottleneck(const geometry::Pose& X_RO_demo, const geometry::Pose& X_RO_test,
                                  const geometry::Pose& X_RB);

}  // namespace odil::tasks
