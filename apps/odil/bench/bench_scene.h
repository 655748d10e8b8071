#pragma once
// Scenes of `odil bench matchers` (docs/bench-matchers.md): one benchmark object on the default
// scene's table (its table, lights and global camera), optional distractor objects, and the
// servoing arm's wrist camera placed by IK. This is evaluator code: it reads and sets simulator
// ground truth, which the estimators under test never see.

#include <cstdint>
#include <string>
#include <vector>

#include "odil/geometry/pose.h"
#include "odil/kinematics/ik.h"
#include "odil/robot/types.h"
#include "odil/sim/scene.h"
#include "odil/sim/world.h"

namespace odil::app {

/// One benchmark object: an asset of assets/objects and a texture variant of it.
struct BenchObjectSpec {
  std::string asset;                      ///< e.g. "bench_can" (assets/objects/bench_can.yaml).
  std::uint64_t texture_seed_offset = 0;  ///< 0 = the asset's own print; else another print.
  std::string label;                      ///< Row label, e.g. "bench_can" or "bench_can#2".
};

/// The assets the benchmark cycles through (12, as the paper's 12 objects).
const std::vector<std::string>& BenchObjectAssets();
/// Object `index` (0-based): asset index % 12, with a new print (texture seed offset) for every
/// further round through the list, so any number of distinct objects can be asked for.
BenchObjectSpec BenchObjectByIndex(int index);

/// Where the benchmark object stands (object frame at its bottom centre, table top z = 0, in R):
/// in front of the right arm, at a yaw that differs per object so the prints are not all seen
/// square-on.
geometry::Pose BenchObjectPose(int object_index);

/// A pose far below the floor (z = -0.75 m in R), where an object is hidden from every camera:
/// distractors wait there while the object is benchmarked alone. `slot` keeps them apart.
geometry::Pose ParkedPose(int slot);

/// The default scene's table, background, lights and global camera with these objects: the task
/// object is called "target" (labelled in the masks), the distractors "distractor0", ... (not
/// labelled), all first placed with ParkedPose except the target (BenchObjectPose(0)).
sim::SceneDescription MakeBenchScene(const BenchObjectSpec& target,
                                     const std::vector<BenchObjectSpec>& distractors);

/// Index of the eye-in-hand camera on `arm` in `world`, or -1.
int FindWristCamera(const sim::World& world, robot::Arm arm);

/// Joint positions that put the wrist camera at X_RCw (its true optical-frame pose in R), i.e.
/// the TCP at X_RCw * X_ECw⁻¹ with the camera's true extrinsics X_ECw; 6-DoF IK from `seed`
/// (keeps the seed's branch for nearby targets). Returns false (q untouched) if IK fails.
[[nodiscard]] bool SolveWristCameraPose(const kinematics::IkSolver& ik, const geometry::Pose& X_RCw,
                                        const geometry::Pose& X_ECw, const robot::ArmJoints& seed,
                                        robot::ArmJoints* q);

}  // namespace odil::app
