// End-to-end trials (issue 5's main job): record the one demonstration of a task with the
// scripted demonstrator, then run ODIL on seeded test placements: 3-VS back to the bottleneck,
// the coordinated trajectory adapted by the estimated dX_RO and executed, the evaluator's
// verdict from ground truth.

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <stdexcept>
#include <string>

#include "odil/kinematics/arm_model.h"
#include "odil/tasks/demonstrator.h"
#include "odil/trial/trial.h"

namespace odil::trial {
namespace {

demo::Demonstration RecordDemo(const tasks::TaskSpec& task) {
  sim::WorldOptions options;
  options.seed = 100;
  auto world = tasks::MakeWorld(task, options);
  const tasks::DemonstratorResult recorded = tasks::RecordDemonstration(*world, task);
  EXPECT_TRUE(recorded.ok()) << recorded.message;
  return recorded.demonstration;
}

void Print(const TrialResult& r) {
  if (std::getenv("ODIL_TRIAL_VERBOSE") != nullptr) {
    for (const servo::StepRecord& s : r.servo.steps) {
      std::printf("  t=%5.1f %-9s e %.4f %.4f inl %d/%d |V| %.4f %.4f %4.0f ms %s\n", s.t_s,
                  servo::ToString(s.stage), s.error_translation_m, s.error_rotation_rad,
                  s.wrist_inliers, s.wrist_matches, s.V_RE.head<3>().norm(),
                  s.V_RE.tail<3>().norm(), s.compute_ms, s.event.c_str());
    }
  }
  std::printf("%s seed %llu: %s%s%s | servo %.1f s, error %.2f mm / %.3f deg | dX_RO error %.2f mm "
              "/ %.3f deg | exec %.1f s | wall %.1f s\n",
              r.task.c_str(), static_cast<unsigned long long>(r.seed),
              r.success ? "success" : "FAILED ", r.failure_stage.c_str(),
              r.failure_reason.empty() ? "" : (": " + r.failure_reason).c_str(),
              r.servo.duration_s, 1e3 * r.servo_error_m, r.servo_error_rad * 180.0 / M_PI,
              1e3 * r.dX_RO_error_m, r.dX_RO_error_rad * 180.0 / M_PI, r.execution_s, r.wall_s);
}

// Stabilize-Act on the 11 mm hole with 2 mm clearance: the left arm grasps and lifts the
// sharpener while the right arm waits at the bottleneck, then the right arm inserts the pencil.
// `odil run` succeeded on seeds 1-6 when measured (servo 0.47-0.89 mm, docs/tasks.md); seed 3 is
// the test's default because its placement turns the sharpener the most of them (-46°).
// Plain objects (issue 21): a sharpener of one colour gives the wrist camera a handful of
// features (2-4 per frame, measured), too few for stage 2 (15 inliers) or a homography; the
// servo verifies the prior, fuses and finishes on the object's shape instead.
TEST(Trial, PlainSharpenerServoesOnItsShape) {
  const tasks::TaskSpec task = tasks::LoadTask("insert_pencil");
  sim::WorldOptions demo_world;
  demo_world.seed = 100;
  demo_world.plain_task_objects = true;
  auto world = tasks::MakeWorld(task, demo_world);
  const tasks::DemonstratorResult recorded = tasks::RecordDemonstration(*world, task);
  ASSERT_TRUE(recorded.ok()) << recorded.message;
  const demo::Demonstration& demo = recorded.demonstration;
  TrialOptions options;
  options.seed = 1;
  options.world.plain_task_objects = true;
  const TrialResult r = RunTrial(demo, task, options);
  Print(r);
  EXPECT_TRUE(r.success) << r.failure_stage << ": " << r.failure_reason;
  EXPECT_LT(r.servo_error_m, 0.002);
  int geometric_steps = 0, max_matches = 0;
  bool stage3_on_depth = false;
  for (const servo::StepRecord& s : r.servo.steps) {
    geometric_steps += s.geometry_dofs >= 4;
    max_matches = std::max(max_matches, s.wrist_matches);
    stage3_on_depth |= s.event.find("on the wrist depth") != std::string::npos;
  }
  std::printf("  %d steps with a geometric measurement; at most %d feature matches\n",
              geometric_steps, max_matches);
  EXPECT_GT(geometric_steps, 10);
  EXPECT_LT(max_matches, 15) << "the object is not plain";
  EXPECT_TRUE(stage3_on_depth);

  // Without the geometric measurement the same trial fails, and says why in the wrist camera's
  // own terms.
  TrialOptions features_only = options;
  features_only.servo.use_geometry = false;
  const TrialResult blind = RunTrial(demo, task, features_only);
  EXPECT_FALSE(blind.success);
  EXPECT_NE(blind.failure_reason.find("feature matches on the task object"), std::string::npos)
      << blind.failure_reason;

  // A plain demo is not replayed in a printed world (the lab differs).
  TrialOptions printed = options;
  printed.world.plain_task_objects = false;
  try {
    (void)RunTrial(demo, task, printed);
    ADD_FAILURE() << "a plain demo ran in a printed world";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("plain task objects"), std::string::npos) << e.what();
  }
}

TEST(Trial, InsertPencilEndToEnd) {
  const tasks::TaskSpec task = tasks::LoadTask("insert_pencil");
  const demo::Demonstration demo = RecordDemo(task);
  TrialOptions options;
  options.seed = std::getenv("ODIL_TRIAL_SEED") ? std::stoull(std::getenv("ODIL_TRIAL_SEED")) : 3;
  const TrialResult r = RunTrial(demo, task, options, [](const std::string& what) {
    std::printf("  %s\n", what.c_str());
  });
  Print(r);
  EXPECT_TRUE(r.success) << r.failure_stage << ": " << r.failure_reason;
  // The insertion itself needs the pencil within ~2 mm of the hole's axis (the task's
  // tolerance), so the servo must end well inside that.
  EXPECT_LT(r.servo_error_m, 0.002);

  // The key frames carry what the servo matched on them (the report draws it, issue 23): the
  // registration's correspondences on the global frame, the wrist inliers from stage 2 on. At
  // convergence a wrist feature sits within a few pixels of where it was at the bottleneck.
  auto mean_shift_px = [](const servo::PixelPairs& p) {
    double sum = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      sum += cv::norm(p.live_px[i] - p.bottleneck_px[i]);
    }
    return sum / static_cast<double>(p.size());
  };
  const StageFrame* stage2 = nullptr;
  const StageFrame* converged = nullptr;
  for (const StageFrame& f : r.stage_frames) {
    if (f.label == "stage2 begins" && stage2 == nullptr) stage2 = &f;
    if (f.label == "converged") converged = &f;
  }
  ASSERT_NE(stage2, nullptr);
  ASSERT_NE(converged, nullptr);
  EXPECT_FALSE(stage2->global_pairs.empty());
  ASSERT_FALSE(stage2->wrist_pairs.empty());
  ASSERT_FALSE(converged->wrist_pairs.empty());
  for (const cv::Point2f& px : converged->wrist_pairs.live_px) {
    EXPECT_TRUE(px.x >= 0 && px.y >= 0 && px.x < converged->wrist_rgb.cols &&
                px.y < converged->wrist_rgb.rows);
  }
  std::printf("  mean wrist shift: %.1f px at stage 2's start, %.1f px at convergence\n",
              mean_shift_px(stage2->wrist_pairs), mean_shift_px(converged->wrist_pairs));
  EXPECT_LT(mean_shift_px(converged->wrist_pairs), 5.0);
  EXPECT_GT(mean_shift_px(stage2->wrist_pairs), mean_shift_px(converged->wrist_pairs));

  // The hold watch stops a trial at once (issue 23, `holds:`): with a 10 um slip bound the
  // pencil's first movement in the grasp (0.05 mm in the first servo step, measured) counts as
  // lost, and the trial ends with cause "dropped" instead of servoing an empty hand.
  tasks::TaskSpec strict = task;
  ASSERT_EQ(strict.holds.size(), 1u);
  strict.holds[0].max_slip_m = 1e-5;
  const TrialResult dropped = RunTrial(demo, strict, options);
  EXPECT_EQ(dropped.failure_stage, "dropped");
  EXPECT_EQ(dropped.failure_reason.rfind("pencil dropped by the right gripper during the servo", 0),
            0u)
      << dropped.failure_reason;
  // Stopped within a few control periods of the arm's first motion, which waits for the
  // global prior (servo.global_latency_s after the first global frame, issue 22).
  EXPECT_LE(dropped.servo.duration_s, options.servo.global_latency_s + 0.5);
  EXPECT_FALSE(dropped.success);
}

TEST(Trial, LiftRackEndToEnd) {
  const tasks::TaskSpec task = tasks::LoadTask("lift_rack");
  const demo::Demonstration demo = RecordDemo(task);
  TrialOptions options;
  // Seeds 1, 2, 3, 5 succeeded and 4 failed in adaptation (a branch jump) when measured; the
  // benchmark measures the rate.
  options.seed = std::getenv("ODIL_TRIAL_SEED") ? std::stoull(std::getenv("ODIL_TRIAL_SEED")) : 1;
  const TrialResult r = RunTrial(demo, task, options, [](const std::string& what) {
    std::printf("  %s\n", what.c_str());
  });
  Print(r);
  EXPECT_TRUE(r.success) << r.failure_stage << ": " << r.failure_reason;
  EXPECT_LT(r.servo_error_m, 0.003);
}

// Issue 23: a stop (Ctrl-C) while the world is built ends the trial there, and a simulation
// that broke in the set-up (a contact buffer too small for the resting contacts) ends it
// before the servo, with cause physics; neither servoes on.
TEST(Trial, AStopOrABrokenSimulationEndsTheTrialInItsSetUp) {
  const tasks::TaskSpec task = tasks::LoadTask("lift_rack");
  const demo::Demonstration demo = RecordDemo(task);
  TrialOptions stopped;
  std::atomic<bool> stop{true};
  stopped.stop = &stop;
  const TrialResult interrupted = RunTrial(demo, task, stopped);
  EXPECT_TRUE(interrupted.interrupted);
  EXPECT_EQ(interrupted.failure_stage, "setup");
  EXPECT_EQ(interrupted.failure_reason, "interrupted while the world was built");
  EXPECT_TRUE(interrupted.servo.steps.empty());

  TrialOptions cramped;
  cramped.world.mjcf.nconmax = 2;  // The rack and the table alone make more contacts.
  cramped.world.mjcf.njmax = 12;
  const TrialResult broken = RunTrial(demo, task, cramped);
  EXPECT_FALSE(broken.success);
  EXPECT_FALSE(broken.interrupted);
  EXPECT_EQ(broken.failure_stage, "physics");
  EXPECT_NE(broken.failure_reason.find("MuJoCo warning"), std::string::npos)
      << broken.failure_reason;
  EXPECT_TRUE(broken.servo.steps.empty()) << broken.servo.steps.size() << " servo steps";
}

TEST(Trial, RefusesADemoOfAnotherTask) {
  const tasks::TaskSpec pencil = tasks::LoadTask("insert_pencil");
  demo::Demonstration demo;
  demo.task = "lift_rack";
  EXPECT_THROW(RunTrial(demo, pencil, TrialOptions{}), std::invalid_argument);
}

/// A demonstration that carries only what the camera check reads: the task, the servo arm and
/// each view's camera name and intrinsics, taken from `world` (as the demonstrator records them).
demo::Demonstration CameraOnlyDemo(const tasks::TaskSpec& task, const sim::World& world) {
  demo::Demonstration demo;
  demo.task = task.name;
  demo.servo_arm = task.servo_arm;
  demo.global.camera = world.camera_name(0);
  demo.global.frame.intrinsics = world.camera_intrinsics(0);
  demo.wrist.camera = world.camera_name(1);
  demo.wrist.frame.intrinsics = world.camera_intrinsics(1);
  // Consistent with itself and the task (RunTrial checks it): the task's paradigm, X_RB at
  // FK(bottleneck_state).
  demo.plan.paradigm = task.paradigm;
  demo.plan.servo_arm = task.servo_arm;
  demo.X_RB = kinematics::ArmModel::FromDescription(world.robot_description(), task.servo_arm)
                  .TcpPose(demo.bottleneck_state.position_rad[robot::Index(task.servo_arm)]);
  return demo;
}

std::string InvalidArgumentOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

// The servo compares its images with the demo's: another resolution or field of view than the
// demo's is refused, naming the camera, its config key and both values; other noise is not.
TEST(Trial, RefusesACameraThatDiffersFromTheDemo) {
  const tasks::TaskSpec task = tasks::LoadTask("insert_pencil");
  sim::WorldOptions recorded;
  recorded.sensor_noise = false;
  const sim::World demo_world(robot::DefaultRobotDescription(), task.scene, recorded);
  const demo::Demonstration demo = CameraOnlyDemo(task, demo_world);
  EXPECT_EQ(InvalidArgumentOf([&] { CheckCamerasMatchDemo(demo, demo_world); }), "");

  sim::WorldOptions noise = recorded;  // Noise is a legitimate experiment.
  noise.sensor_noise = true;
  noise.cameras.d405.depth_noise.subpixel_sigma_px = 0.2;
  noise.cameras.d415.rgb_noise.read_sigma = 4.0;
  EXPECT_EQ(InvalidArgumentOf([&] {
              CheckCamerasMatchDemo(
                  demo, sim::World(robot::DefaultRobotDescription(), task.scene, noise));
            }),
            "");

  sim::WorldOptions small_wrist = recorded;
  small_wrist.cameras.d405.width = 424;
  small_wrist.cameras.d405.height = 240;
  std::string err = InvalidArgumentOf([&] {
    CheckCamerasMatchDemo(demo,
                          sim::World(robot::DefaultRobotDescription(), task.scene, small_wrist));
  });
  std::printf("  %s\n", err.c_str());
  EXPECT_NE(err.find("wrist camera 'wrist'"), std::string::npos) << err;
  EXPECT_NE(err.find("world.cameras.d405"), std::string::npos) << err;
  EXPECT_NE(err.find("424x240"), std::string::npos) << err;
  EXPECT_NE(err.find("848x480"), std::string::npos) << err;

  sim::WorldOptions wide_global = recorded;  // Same size, another field of view: fx, fy differ.
  wide_global.cameras.d415.fovy_deg = 50.0;
  err = InvalidArgumentOf([&] {
    CheckCamerasMatchDemo(demo,
                          sim::World(robot::DefaultRobotDescription(), task.scene, wide_global));
  });
  EXPECT_NE(err.find("global camera"), std::string::npos) << err;
  EXPECT_NE(err.find("world.cameras.d415"), std::string::npos) << err;
  EXPECT_NE(err.find("1280x720, fx"), std::string::npos) << err;

  // RunTrial checks before the servo starts (a trial with the small wrist camera is refused).
  TrialOptions options;
  options.world = small_wrist;
  err = InvalidArgumentOf([&] { (void)RunTrial(demo, task, options); });
  EXPECT_NE(err.find("world.cameras.d405"), std::string::npos) << err;
}

// Issue 23: a demo whose plan has another paradigm than the task, or whose X_RB is not where its
// bottleneck_state puts the TCP, loaded and was replayed.
TEST(Trial, RefusesADemoThatDisagreesWithItselfOrTheTask) {
  const tasks::TaskSpec task = tasks::LoadTask("insert_pencil");
  sim::WorldOptions recorded;
  recorded.sensor_noise = false;
  const sim::World demo_world(robot::DefaultRobotDescription(), task.scene, recorded);
  auto error_of = [&](const demo::Demonstration& demo) {
    try {
      TrialOptions options;
      options.world = recorded;
      options.world.cameras.d405.width =
          424;  // Fails later, at the camera check, if it gets there.
      options.world.cameras.d405.height = 240;
      (void)RunTrial(demo, task, options);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  demo::Demonstration demo = CameraOnlyDemo(task, demo_world);
  EXPECT_NE(error_of(demo).find("world.cameras.d405"), std::string::npos);  // Consistent: past.
  demo.plan.paradigm = coordination::Paradigm::kActAct;
  std::string err = error_of(demo);
  EXPECT_NE(err.find("plan.paradigm is act-act, the task insert_pencil's is stabilize-act"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("(demo.yaml plan.paradigm)"), std::string::npos) << err;
  // A demo read from a folder is named by its path, so that a bench's or a script's user knows
  // which of their demos it is.
  demo.loaded_from = "/data/demos/pencil_3";
  err = error_of(demo);
  EXPECT_NE(err.find("(/data/demos/pencil_3/demo.yaml plan.paradigm)"), std::string::npos) << err;
  demo = CameraOnlyDemo(task, demo_world);
  demo.X_RB = demo.X_RB * geometry::Pose::FromTranslation(Eigen::Vector3d(0.005, 0.0, 0.0));
  demo.loaded_from = "/data/demos/pencil_3";
  err = error_of(demo);
  EXPECT_NE(err.find("X_RB is 5.00 mm / 0.000 deg from the TCP pose its bottleneck_state gives"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("right arm; /data/demos/pencil_3/demo.yaml X_RB, bottleneck_state)"),
            std::string::npos)
      << err;
}

}  // namespace
}  // namespace odil::trial

namespace odil::trial {
namespace {

// A demo records its lab (the simulated robot instance and cameras, reality.h); a trial on
// another robot_seed, or with the robot's kinematic errors switched off, is refused naming both.
TEST(Trial, RefusesATrialOnAnotherRobotThanTheDemos) {
  const tasks::TaskSpec task = tasks::LoadTask("lift_rack");
  sim::WorldOptions recorded;
  recorded.sensor_noise = false;
  const sim::World demo_world(robot::DefaultRobotDescription(), task.scene, recorded);
  demo::Demonstration demo = CameraOnlyDemo(task, demo_world);
  demo.sim_lab = demo_world.LabDescription();
  EXPECT_NE(demo.sim_lab.find("robot_seed 1; kinematic errors"), std::string::npos) << demo.sim_lab;
  auto error_of = [&](const sim::WorldOptions& world) {
    try {
      TrialOptions options;
      options.world = world;
      options.world.cameras.d405.width = 424;  // Fails at the camera check if it gets there.
      (void)RunTrial(demo, task, options);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error_of(recorded).find("world.cameras.d405"), std::string::npos);  // Same lab: past.
  sim::WorldOptions other = recorded;
  other.reality.robot_seed = 2;
  std::string err = error_of(other);
  EXPECT_NE(err.find("recorded on another simulated robot and cameras (demo.yaml sim_lab: "
                     "robot_seed 1;"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("this trial's world (robot_seed 2;"), std::string::npos) << err;
  other = recorded;
  other.reality.robot.kinematic_errors = false;
  err = error_of(other);
  EXPECT_NE(err.find("another simulated robot"), std::string::npos) << err;
  // A demo without a lab (real hardware, an older odil) is not checked.
  demo.sim_lab.clear();
  EXPECT_NE(error_of(other).find("world.cameras.d405"), std::string::npos);
}

}  // namespace
}  // namespace odil::trial
