// odil sim render: render the default (or a given) scene from both cameras and write what the
// controller may know (images, intrinsics, calibrated extrinsics) apart from what only the
// evaluator may know (ground_truth.json).

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <optional>

#include "cli_checks.h"
#include "commands.h"
#include "interrupt_guard.h"
#include "odil/camera/image_io.h"
#include "odil/config/output_dir.h"
#include "odil/sim/world.h"
#include "odil/trial/trial.h"
#include "pose_json.h"

namespace odil::app {

namespace {

using nlohmann::json;

struct RenderArgs {
  std::string scene = "default";
  std::uint64_t seed = 0;
  std::string out;
  bool force = false;
  bool no_noise = false;
  std::string config;
};

void WriteJson(const std::string& path, const json& j) {
  std::ofstream out(path);
  out << j.dump(2) << "\n";
  if (!out) throw std::runtime_error(path + ": cannot write");
}

void RunRender(const RenderArgs& args) {
  const auto t0 = std::chrono::steady_clock::now();
  // Before the output folder is locked and staged: a Ctrl-C or SIGTERM ends the command at the
  // next check with both removed (OutputDir's destructor), nothing written.
  const InterruptGuard interrupt;
  auto stop_if_interrupted = [&] {
    if (interrupt.interrupted()) {
      throw std::runtime_error("sim render interrupted (Ctrl-C or SIGTERM); nothing written");
    }
  };
  // The config file's world section (noise, calibration error, rendering, physics), if given.
  trial::TrialOptions effective = LoadConfigOrDefaults(args.config);
  sim::SceneDescription scene = sim::LoadScene(args.scene);
  config::OutputDir out(args.out, args.force, {args.config});
  sim::WorldOptions& options = effective.world;
  options.seed = args.seed;
  if (args.no_noise) options.sensor_noise = false;
  options.stop = &InterruptGuard::flag();  // Honoured between the parts of the construction.
  std::fprintf(stderr, "odil sim render: building scene '%s' (Ctrl-C stops, nothing is written)\n",
               scene.name.c_str());
  std::optional<sim::World> built;
  try {
    built.emplace(robot::DefaultRobotDescription(), scene, options);
  } catch (const sim::WorldBuildInterrupted&) {
    stop_if_interrupted();
    throw;
  }
  sim::World& world = *built;
  world.Advance(0.2);  // Let objects settle on the table.

  json cameras = json::array();
  json truth_cameras = json::array();
  for (int i = 0; i < world.num_cameras(); ++i) {
    const std::string prefix =
        world.camera_mount(i) == robot::CameraMount::kEyeToHand ? "global" : "wrist";
    stop_if_interrupted();
    sim::Capture capture = world.CaptureCamera(i, /*with_labels=*/true);
    camera::WriteRgbPng(out.Path(prefix + "_rgb.png"), capture.frame.rgb);
    camera::WriteDepthPng(out.Path(prefix + "_depth.png"), capture.frame.depth_m, 1000.0);
    camera::WriteMaskPng(out.Path(prefix + "_mask.png"), capture.task_mask);
    const bool eye_in_hand = world.camera_mount(i) == robot::CameraMount::kEyeInHand;
    json c = {{"name", world.camera_name(i)},
              {"role", prefix},
              {"model", world.camera_model(i).name},
              {"mount", eye_in_hand ? "eye_in_hand" : "eye_to_hand"},
              {"intrinsics", IntrinsicsToJson(world.camera_intrinsics(i))},
              {"rgb", prefix + "_rgb.png"},
              {"depth", prefix + "_depth.png"},
              {"depth_units_per_m", 1000.0},
              {"mask", prefix + "_mask.png"}};
    const std::string extrinsics_name = eye_in_hand ? "X_EC" : "X_RC";
    c[extrinsics_name + "_calibrated"] = PoseToJson(world.calibrated_extrinsics(i));
    if (eye_in_hand) c["arm"] = robot::ToString(world.camera_arm(i));
    cameras.push_back(c);
    truth_cameras.push_back({{"name", world.camera_name(i)},
                             {extrinsics_name, PoseToJson(world.TrueCameraExtrinsics(i))},
                             {"X_RC", PoseToJson(world.TrueCameraPoseInRobot(i))}});
  }
  camera::WriteRgbPng(out.Path("overview.png"), world.RenderOverview());
  const robot::JointState js = world.joint_state();
  json joints;
  for (robot::Arm arm : {robot::Arm::kLeft, robot::Arm::kRight}) {
    const auto& q = js.q(arm);
    joints[robot::ToString(arm)] = std::vector<double>(q.data(), q.data() + q.size());
  }
  WriteJson(out.Path("cameras.json"),
            {{"format", "odil.cameras"},
             {"version", 1},
             {"note",
              "What the controller may know: intrinsics, calibrated (imprecise) "
              "extrinsics and joint positions. Frames: docs/frames.md."},
             {"scene", scene.name},
             {"seed", args.seed},
             {"joint_positions_rad", joints},
             {"cameras", cameras}});
  json objects = json::array();
  for (const sim::ObjectInstance& o : scene.objects) {
    objects.push_back({{"name", o.name},
                       {"task_object", o.task_object},
                       {"X_RO", PoseToJson(world.ObjectPose(o.name))}});
  }
  WriteJson(out.Path("ground_truth.json"),
            {{"format", "odil.ground_truth"},
             {"version", 1},
             {"note", "For evaluation only: the controller never reads this."},
             {"X_WR", PoseToJson(world.X_WR())},
             {"X_RE_left", PoseToJson(world.TcpPoseInRobot(robot::Arm::kLeft))},
             {"X_RE_right", PoseToJson(world.TcpPoseInRobot(robot::Arm::kRight))},
             {"cameras", truth_cameras},
             {"objects", objects}});
  WriteConfigYaml(out, effective);
  stop_if_interrupted();
  out.Commit();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("odil sim render: scene '%s', seed %llu: wrote %s in %.2f s\n", scene.name.c_str(),
              static_cast<unsigned long long>(args.seed), out.target().c_str(), seconds);
}

}  // namespace

void RegisterSimCommands(CLI::App& app) {
  CLI::App* sim = app.add_subcommand("sim", "The simulated world");
  sim->require_subcommand(1);
  auto args = std::make_shared<RenderArgs>();
  CLI::App* render = sim->add_subcommand(
      "render", "Render a scene from the global and wrist cameras and write the images");
  render->add_option("--scene", args->scene, "Built-in scene name or path to a scene YAML")
      ->capture_default_str();
  render->add_option("--seed", args->seed, "Seed for sensor noise and calibration error")
      ->capture_default_str()
      ->check(SeedCheck());
  render->add_option("--out", args->out, "Output folder")->required();
  render->add_flag("--force", args->force, "Replace a non-empty output folder");
  render->add_flag("--no-noise", args->no_noise,
                   "Render without sensor noise (overrides the config's world.sensor_noise)");
  AddConfigOption(*render, &args->config)
      ->description(
          "YAML configuration (docs/config.md): its world section is used; the "
          "effective one is written to OUT/config.yaml");
  render->callback([args] { RunRender(*args); });
}

}  // namespace odil::app
