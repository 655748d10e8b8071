// odil robot frames: the frames a task author needs, printed (and drawn) instead of worked out by
// hand (issue 23: finding the TCP's closing axis and where the wrist camera sits took hand
// calculation from three docs). Without a task: the robot's own frames. With a task: where the
// servo arm's TCP and wrist camera are at the task's bottleneck, and where the task object
// appears in both cameras. `--picture` draws the frames on the two cameras' images.
//
// Ground truth (the simulator's true camera poses) is used here: this is an authoring tool, not
// the controller.

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include "cli_checks.h"
#include "commands.h"
#include "odil/camera/image_io.h"
#include "odil/camera/intrinsics.h"
#include "odil/config/user_path.h"
#include "odil/geometry/so3.h"
#include "odil/robot/description.h"
#include "odil/sim/world.h"
#include "odil/tasks/demonstrator.h"
#include "odil/tasks/task_spec.h"
#include "odil/trial/trial.h"

namespace odil::app {

namespace {

using geometry::Pose;

struct FramesArgs {
  std::string task;
  std::string task_file;
  std::string picture;
  std::string config;
  bool force = false;
};

constexpr double kRadToDeg = 180.0 / M_PI;

std::string Vec(const Eigen::Vector3d& v, int decimals = 3) {
  // Values that print as zero print as 0, not -0.
  const double shown_zero = 0.5 * std::pow(10.0, -decimals);
  const auto c = [&](double x) { return std::abs(x) < shown_zero ? 0.0 : x; };
  char text[96];
  std::snprintf(text, sizeof(text), "[%.*f, %.*f, %.*f]", decimals, c(v.x()), decimals, c(v.y()),
                decimals, c(v.z()));
  return text;
}

/// "xyz [x, y, z] m, rpy_deg [r, p, y]": the task and robot files' own pose notation.
std::string PoseText(const Pose& X) {
  return "xyz " + Vec(X.translation()) + " m, rpy_deg " +
         Vec(kRadToDeg * geometry::RollPitchYaw(X.rotation().toRotationMatrix()), 1);
}

/// The name of the axis of R closest to `v` with its sign, e.g. "-z", for a quick reading.
std::string NearestAxis(const Eigen::Vector3d& v) {
  Eigen::Index i = 0;
  v.cwiseAbs().maxCoeff(&i);
  const char* names[] = {"x", "y", "z"};
  return std::string(v[i] < 0 ? "-" : "+") + names[i];
}

void PrintConventions() {
  std::printf(
      "Conventions: X_AB is frame B in frame A; xyz in m; rpy_deg = fixed-axis roll, pitch, yaw\n"
      "(R = Rz(yaw) Ry(pitch) Rx(roll)), as in task, object and robot files. Camera frames are\n"
      "OpenCV optical frames: x image right, y image down, z along the optical axis.\n\n"
      "R  robot base: x forward (towards the table), y to the robot's left, z up; the table top "
      "is z = 0.\n");
}

void PrintArm(const robot::RobotDescription& robot, robot::Arm arm) {
  const robot::ArmDescription& a = robot.arm(arm);
  const robot::GripperDescription& g = a.gripper;
  const Pose X_flange_E = g.X_flange_gripper * g.X_gripper_tcp;
  std::printf("\n%s arm\n", robot::ToString(arm));
  std::printf("  E (TCP, between the pad centres) in the flange: %s\n",
              PoseText(X_flange_E).c_str());
  // The fingers slide along the gripper's x axis (sim/mjcf.cc), seen in E through X_gripper_tcp.
  const Eigen::Vector3d closing_E = g.X_gripper_tcp.rotation().inverse() * Eigen::Vector3d::UnitX();
  std::printf(
      "  E axes: z = approach (out of the gripper, between the pads); x = closing axis\n"
      "          (the pads slide along %s of E, opening 0 to %.0f mm); y = z cross x\n",
      Vec(closing_E, 0).c_str(), 2000.0 * g.finger_travel_m);
  for (const robot::MountedCameraDescription& c : a.cameras) {
    const Pose& X_EC = c.X_tcp_camera;
    const Eigen::Matrix3d R_EC = X_EC.rotation().toRotationMatrix();
    const Eigen::Vector3d optical_E = R_EC.col(2);
    const double tilt_deg = kRadToDeg * std::acos(std::clamp(optical_E.z(), -1.0, 1.0));
    std::printf("  wrist camera '%s' (%s), X_EC: %s\n", c.name.c_str(), c.model.c_str(),
                PoseText(X_EC).c_str());
    std::printf(
        "    in E: optical axis %s (%.1f deg from the approach axis), image right %s,\n"
        "          image down %s; the lens sits %.0f mm along E x, %.0f mm along y, %.0f "
        "mm along z\n",
        Vec(optical_E).c_str(), tilt_deg, Vec(R_EC.col(0)).c_str(), Vec(R_EC.col(1)).c_str(),
        1000.0 * X_EC.translation().x(), 1000.0 * X_EC.translation().y(),
        1000.0 * X_EC.translation().z());
  }
}

/// "pixel (u, v) of its W x H image, d m along its optical axis", or why it is not seen.
std::string SeenAt(const camera::Intrinsics& K, const Pose& X_RC, const Eigen::Vector3d& p_R) {
  const Eigen::Vector3d p_C = X_RC.inverse() * p_R;
  if (p_C.z() <= 0.0) return "behind the camera";
  const Eigen::Vector2d uv = camera::Project(K, p_C);
  char text[160];
  const bool inside = uv.x() >= 0 && uv.y() >= 0 && uv.x() < K.width && uv.y() < K.height;
  std::snprintf(text, sizeof(text),
                "%s pixel (%.0f, %.0f) of its %d x %d image, %.3f m along its "
                "optical axis",
                inside ? "at" : "OUTSIDE the image, at", uv.x(), uv.y(), K.width, K.height,
                p_C.z());
  return text;
}

// --- The picture: frames drawn on the cameras' images --------------------------------------

/// Draws frame X_RF's axes (x red, y green, z blue; RGB image) with a label, if in front.
void DrawFrame(cv::Mat& rgb, const camera::Intrinsics& K, const Pose& X_RC, const Pose& X_RF,
               double length_m, const std::string& label, cv::Point label_offset = {6, -6}) {
  const Pose X_CF = X_RC.inverse() * X_RF;
  const Eigen::Vector3d o = X_CF.translation();
  if (o.z() <= 0.01) return;
  const auto pixel = [&](const Eigen::Vector3d& p_C) {
    const Eigen::Vector2d uv = camera::Project(K, p_C);
    return cv::Point(static_cast<int>(std::lround(uv.x())), static_cast<int>(std::lround(uv.y())));
  };
  const cv::Scalar colours[3] = {{230, 40, 40}, {40, 200, 40}, {40, 90, 255}};
  const int thickness = std::max(2, K.width / 400);
  for (int axis = 0; axis < 3; ++axis) {
    const Eigen::Vector3d tip = X_CF * (length_m * Eigen::Vector3d::Unit(axis));
    if (tip.z() <= 0.01) continue;
    cv::line(rgb, pixel(o), pixel(tip), colours[axis], thickness, cv::LINE_AA);
  }
  const double scale = 0.45 * K.width / 640.0;
  const cv::Point at = pixel(o) + label_offset;
  cv::putText(rgb, label, at, cv::FONT_HERSHEY_SIMPLEX, scale, {255, 255, 255}, thickness + 1,
              cv::LINE_AA);
  cv::putText(rgb, label, at, cv::FONT_HERSHEY_SIMPLEX, scale, {20, 20, 20}, 1, cv::LINE_AA);
}

/// The wrist camera's field of view as a pyramid to `depth_m`, drawn in the global image.
void DrawFrustum(cv::Mat& rgb, const camera::Intrinsics& K_global, const Pose& X_RCg,
                 const camera::Intrinsics& K_wrist, const Pose& X_RCw, double depth_m) {
  const Pose X_CgCw = X_RCg.inverse() * X_RCw;
  const auto pixel = [&](const Eigen::Vector3d& p_Cw) -> std::optional<cv::Point> {
    const Eigen::Vector3d p = X_CgCw * p_Cw;
    if (p.z() <= 0.01) return std::nullopt;
    const Eigen::Vector2d uv = camera::Project(K_global, p);
    return cv::Point(static_cast<int>(std::lround(uv.x())), static_cast<int>(std::lround(uv.y())));
  };
  const double corners_uv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  std::optional<cv::Point> corner[4];
  for (int i = 0; i < 4; ++i) {
    corner[i] = pixel(camera::Lift(K_wrist, corners_uv[i][0] * K_wrist.width,
                                   corners_uv[i][1] * K_wrist.height, depth_m));
  }
  const std::optional<cv::Point> apex = pixel(Eigen::Vector3d::Zero());
  const cv::Scalar colour{250, 210, 40};
  for (int i = 0; i < 4; ++i) {
    if (!corner[i]) continue;
    if (apex) cv::line(rgb, *apex, *corner[i], colour, 1, cv::LINE_AA);
    if (corner[(i + 1) % 4])
      cv::line(rgb, *corner[i], *corner[(i + 1) % 4], colour, 1, cv::LINE_AA);
  }
}

void WritePicture(sim::World& world, const tasks::TaskSpec* task, const FramesArgs& args) {
  const int global = 0;
  int wrist = -1;
  for (int i = 0; i < world.num_cameras(); ++i) {
    if (world.camera_mount(i) == robot::CameraMount::kEyeInHand &&
        (task == nullptr || world.camera_arm(i) == task->servo_arm)) {
      wrist = i;
      break;
    }
  }
  cv::Mat global_rgb = world.CaptureCamera(global, false).frame.rgb.clone();
  const camera::Intrinsics Kg = world.true_camera_intrinsics(global);
  const Pose X_RCg = world.TrueCameraPoseInRobot(global);
  const auto draw_all = [&](cv::Mat& rgb, const camera::Intrinsics& K, const Pose& X_RC) {
    DrawFrame(rgb, K, X_RC, Pose(), 0.1, "R");
    for (robot::Arm arm : {robot::Arm::kLeft, robot::Arm::kRight}) {
      DrawFrame(rgb, K, X_RC, world.TcpPoseInRobot(arm), 0.05,
                std::string("E ") + robot::ToString(arm));
    }
    if (task != nullptr) {
      DrawFrame(rgb, K, X_RC, world.ObjectPose(task->task_object), 0.05, "O " + task->task_object);
    }
  };
  draw_all(global_rgb, Kg, X_RCg);
  cv::Mat picture = global_rgb;
  if (wrist >= 0) {
    const camera::Intrinsics Kw = world.true_camera_intrinsics(wrist);
    const Pose X_RCw = world.TrueCameraPoseInRobot(wrist);
    DrawFrustum(global_rgb, Kg, X_RCg, Kw, X_RCw, 0.25);
    DrawFrame(global_rgb, Kg, X_RCg, X_RCw, 0.04, "C " + world.camera_name(wrist), {8, 22});
    cv::Mat wrist_rgb = world.CaptureCamera(wrist, false).frame.rgb.clone();
    draw_all(wrist_rgb, Kw, X_RCw);
    // Side by side at the global image's height.
    cv::Mat wrist_scaled;
    const double scale = static_cast<double>(global_rgb.rows) / wrist_rgb.rows;
    cv::resize(wrist_rgb, wrist_scaled, cv::Size(), scale, scale, cv::INTER_AREA);
    cv::hconcat(global_rgb, wrist_scaled, picture);
  }
  // At most 1600 px wide: a picture for docs and reports, not a sensor image.
  constexpr int kMaxWidth = 1600;
  if (picture.cols > kMaxWidth) {
    cv::Mat small;
    const double scale = static_cast<double>(kMaxWidth) / picture.cols;
    cv::resize(picture, small, cv::Size(), scale, scale, cv::INTER_AREA);
    picture = small;
  }
  camera::WriteRgbPng(args.picture, picture);
  std::printf(
      "\npicture: %s (left: the global camera; right: the %s wrist camera; axes x red, y "
      "green, z blue; the wrist camera's view to 25 cm in yellow)\n",
      args.picture.c_str(), wrist >= 0 ? robot::ToString(world.camera_arm(wrist)) : "(no)");
}

void CheckPicturePath(const FramesArgs& args) {
  if (args.picture.empty()) return;
  const config::PathStatus status = config::InspectPath(args.picture);
  if (status.kind == config::PathKind::kMissing) return;
  if (status.kind != config::PathKind::kRegularFile) {
    throw std::runtime_error("--picture " + config::ShownText(args.picture) +
                             " exists and is not a file");
  }
  if (!args.force) {
    throw std::runtime_error("--picture " + config::ShownText(args.picture) +
                             " exists (use --force to replace it)");
  }
}

void RunFrames(const FramesArgs& args) {
  if (!args.task.empty() && !args.task_file.empty()) {
    throw std::runtime_error("give at most one of --task NAME or --task-file FILE");
  }
  CheckPicturePath(args);
  const trial::TrialOptions configured = LoadConfigOrDefaults(args.config);
  const robot::RobotDescription robot = robot::DefaultRobotDescription();
  std::printf("odil robot frames: %s (assets/robot/yumi.yaml)\n\n", robot.name.c_str());
  PrintConventions();
  for (robot::Arm arm : {robot::Arm::kLeft, robot::Arm::kRight}) PrintArm(robot, arm);

  std::optional<tasks::TaskSpec> task;
  if (!args.task.empty() || !args.task_file.empty()) {
    task = args.task.empty() ? tasks::LoadTaskFile(args.task_file) : tasks::LoadTask(args.task);
  }
  sim::WorldOptions world_options = configured.world;
  world_options.sensor_noise = false;
  std::unique_ptr<sim::World> world =
      task ? tasks::MakeWorld(*task, world_options)
           : std::make_unique<sim::World>(robot, sim::LoadScene("default"), world_options);
  if (!task) world->Advance(0.2);  // Objects settle.
  const int global = 0;
  std::printf(
      "\nglobal camera '%s' (%s), X_RC (true; the controller knows it only through the "
      "hand-eye calibration): %s\n  optical axis in R %s\n",
      world->camera_name(global).c_str(), world->camera_model(global).name.c_str(),
      PoseText(world->TrueCameraPoseInRobot(global)).c_str(),
      Vec(world->TrueCameraPoseInRobot(global).rotation() * Eigen::Vector3d::UnitZ()).c_str());

  if (task) {
    const robot::Arm arm = task->servo_arm;
    const Pose X_RO = world->ObjectPose(task->task_object);
    const Pose X_RB = X_RO * task->X_OB;
    std::printf("\ntask %s (%s): servo arm %s\n", task->name.c_str(), task->source.c_str(),
                robot::ToString(arm));
    std::printf("  task object O '%s' as it settled in the demo scene, X_RO: %s\n",
                task->task_object.c_str(), PoseText(X_RO).c_str());
    std::printf("  bottleneck X_OB (task file): %s\n", PoseText(task->X_OB).c_str());
    std::printf("  bottleneck in R, X_RB = X_RO X_OB: %s\n", PoseText(X_RB).c_str());
    const Eigen::Matrix3d R_RB = X_RB.rotation().toRotationMatrix();
    std::printf(
        "  E at the bottleneck: approach (z) along %s of R (%s), closing axis (x) along %s "
        "(%s)\n",
        Vec(R_RB.col(2)).c_str(), NearestAxis(R_RB.col(2)).c_str(), Vec(R_RB.col(0)).c_str(),
        NearestAxis(R_RB.col(0)).c_str());
    std::string why;
    if (!tasks::MoveTcpLinear(*world, arm, X_RB, 0.1, 0.3, &why)) {
      std::printf("  the %s arm cannot reach the bottleneck: %s\n", robot::ToString(arm),
                  why.c_str());
    } else {
      for (int i = 0; i < world->num_cameras(); ++i) {
        const bool wrist = world->camera_mount(i) == robot::CameraMount::kEyeInHand;
        if (wrist && world->camera_arm(i) != arm) continue;
        const Pose X_RC = world->TrueCameraPoseInRobot(i);
        if (wrist) {
          std::printf("  wrist camera '%s' at the bottleneck, X_RC: %s\n",
                      world->camera_name(i).c_str(), PoseText(X_RC).c_str());
        }
        std::printf("  %s camera sees O's origin %s\n", wrist ? "the wrist" : "the global",
                    SeenAt(world->true_camera_intrinsics(i), X_RC, X_RO.translation()).c_str());
      }
    }
  }
  if (!args.picture.empty()) WritePicture(*world, task ? &*task : nullptr, args);
}

}  // namespace

void RegisterRobotCommand(CLI::App& app) {
  CLI::App* robot = app.add_subcommand("robot", "The simulated robot's description");
  robot->require_subcommand(1);
  auto args = std::make_shared<FramesArgs>();
  CLI::App* cmd = robot->add_subcommand(
      "frames",
      "Print the TCP and camera frames (and, for a task, where they are at its "
      "bottleneck); --picture draws them");
  cmd->add_option("--task", args->task, "A built-in task (odil tasks lists them)");
  cmd->add_option("--task-file", args->task_file, "A task file of your own (docs/tasks.md)");
  cmd->add_option("--picture", args->picture,
                  "PNG to write: the frames drawn on both cameras' images");
  cmd->add_flag("--force", args->force, "Replace an existing --picture file");
  AddConfigOption(*cmd, &args->config);
  cmd->callback([args] { RunFrames(*args); });
}

}  // namespace odil::app
