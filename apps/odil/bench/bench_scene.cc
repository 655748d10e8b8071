#include "bench_scene.h"

#include <cmath>
#include <filesystem>

#include "odil/robot/description.h"

namespace odil::app {

const std::vector<std::string>& BenchObjectAssets() {
  // Boxes, cylinders and compounds with label, speckle, checker and wood prints: rich, repetitive
  // and poor textures, flat and curved faces, as a kitchen table holds.
  static const std::vector<std::string> kAssets = {
      "textured_box",        "mug",           "bench_tea_box",
      "bench_book",          "bench_can",     "bench_jar",
      "bench_checker_block", "bench_l_block", "bench_bottle",
      "bench_speckle_box",   "bench_stack",   "bench_wood_crate"};
  return kAssets;
}

BenchObjectSpec BenchObjectByIndex(int index) {
  const auto& assets = BenchObjectAssets();
  const int n = static_cast<int>(assets.size());
  BenchObjectSpec spec;
  spec.asset = assets[static_cast<std::size_t>(index % n)];
  const int round = index / n;
  // Seeds of one asset's materials are a few apart; 1000 per round cannot collide with them.
  spec.texture_seed_offset = static_cast<std::uint64_t>(1000 * round);
  spec.label = round == 0 ? spec.asset : spec.asset + "#" + std::to_string(round + 1);
  return spec;
}

geometry::Pose BenchObjectPose(int object_index) {
  // 0.40 m in front of the base and 0.12 m to the right: within the right arm's comfortable
  // reach with the camera ~0.3 m above, and every offset of the protocol reachable (measured).
  const double yaw_rad = 0.35 + 0.61 * static_cast<double>(object_index % 12);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return geometry::Pose(R, Eigen::Vector3d(0.40, -0.12, 0.0));
}

geometry::Pose ParkedPose(int slot) {
  return geometry::Pose::FromTranslation(Eigen::Vector3d(
      0.4 * static_cast<double>(slot % 8), 0.4 * static_cast<double>(slot / 8), -2.0));
}

namespace {

sim::ObjectInstance MakeInstance(const BenchObjectSpec& spec, const std::string& name,
                                 const geometry::Pose& X_RO, bool task_object) {
  sim::ObjectInstance o;
  o.name = name;
  const std::filesystem::path yaml =
      std::filesystem::path(robot::AssetDir()) / "objects" / (spec.asset + ".yaml");
  o.object = sim::LoadObject(yaml.string());
  o.X_RO = X_RO;
  o.task_object = task_object;
  o.texture_seed_offset = spec.texture_seed_offset;
  return o;
}

}  // namespace

sim::SceneDescription MakeBenchScene(const BenchObjectSpec& target,
                                     const std::vector<BenchObjectSpec>& distractors) {
  sim::SceneDescription scene = sim::LoadScene("default");
  scene.name = "bench_matchers";
  scene.description = "odil bench matchers: one object on the default table";
  scene.objects.clear();
  scene.objects.push_back(MakeInstance(target, "target", BenchObjectPose(0), true));
  for (std::size_t i = 0; i < distractors.size(); ++i) {
    scene.objects.push_back(MakeInstance(distractors[i], "distractor" + std::to_string(i),
                                         ParkedPose(static_cast<int>(i)), false));
  }
  return scene;
}

int FindWristCamera(const sim::World& world, robot::Arm arm) {
  for (int i = 0; i < world.num_cameras(); ++i) {
    if (world.camera_mount(i) == robot::CameraMount::kEyeInHand && world.camera_arm(i) == arm) {
      return i;
    }
  }
  return -1;
}

bool SolveWristCameraPose(const kinematics::IkSolver& ik, const geometry::Pose& X_RCw,
                          const geometry::Pose& X_ECw, const robot::ArmJoints& seed,
                          robot::ArmJoints* q) {
  kinematics::IkOptions options;
  options.mode = kinematics::IkMode::k6Dof;
  // Set-up, not control: a generous work budget (the pose set never depends on the machine).
  options.max_iterations = 200000;
  const kinematics::IkResult r = ik.Solve(X_RCw * X_ECw.inverse(), seed, options);
  if (!r.ok()) return false;
  *q = r.q;
  return true;
}

}  // namespace odil::app
