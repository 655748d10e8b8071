// sim::RealityOptions in sim::World: each effect of real hardware does what reality.h says,
// is fixed where it belongs to the lab (robot_seed) and varies where it belongs to the session.

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "odil/config/yaml_node.h"
#include "odil/sim/light_colour.h"
#include "odil/sim/world.h"

namespace odil::sim {
namespace {

using geometry::Pose;
using robot::Arm;
using robot::ArmJoints;

// Noise-free and ideal but for what a test switches on.
WorldOptions IdealOptions(std::uint64_t seed = 0) {
  WorldOptions o;
  o.seed = seed;
  o.sensor_noise = false;
  o.reality = RealityOptions::Ideal();
  return o;
}

std::unique_ptr<World> MakeWorld(const WorldOptions& options) {
  auto world =
      std::make_unique<World>(robot::DefaultRobotDescription(), LoadScene("default"), options);
  world->Advance(0.3);
  return world;
}

TEST(Reality, DefaultsAreTheRealisticWorldAndIdealSwitchesEveryEffectOff) {
  const RealityOptions real;
  EXPECT_TRUE(real.robot.kinematic_errors && real.robot.reading_errors &&
              real.robot.controller_dynamics && real.timing.frame_age && real.timing.motion_blur &&
              real.cameras.intrinsics_error && real.cameras.exposure_variation &&
              real.lighting.light_colour);
  const RealityOptions ideal = RealityOptions::Ideal();
  EXPECT_FALSE(ideal.robot.kinematic_errors || ideal.robot.reading_errors ||
               ideal.robot.controller_dynamics || ideal.timing.frame_age ||
               ideal.timing.motion_blur || ideal.cameras.intrinsics_error ||
               ideal.cameras.exposure_variation || ideal.lighting.light_colour);
  EXPECT_NO_THROW(real.Validate());
}

TEST(Reality, OutOfRangeValuesAreRefusedNamingTheField) {
  RealityOptions o;
  o.robot.command_dead_time_s = -0.01;
  try {
    o.Validate();
    FAIL() << "a negative dead time was accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("reality.robot.command_dead_time_s"), std::string::npos)
        << e.what();
  }
  o = RealityOptions();
  o.cameras.focal_error_sigma = 0.5;
  EXPECT_THROW(o.Validate(), config::ConfigError);
}

// The Planckian-locus fit against the CIE 1931 locus as tabulated (e.g. Wyszecki & Stiles,
// Color Science, Table 1(3.11)), and the sRGB matrix against its own white, D65.
TEST(LightColour, ChromaticityFollowsThePlanckianLocusAndD65IsWhite) {
  const struct {
    double cct_k, x, y;
  } locus[] = {{3000, 0.4369, 0.4041},
               {4000, 0.3805, 0.3768},
               {5000, 0.3451, 0.3516},
               {6500, 0.3135, 0.3236}};
  for (const auto& p : locus) {
    const Eigen::Vector2d xy = PlanckianChromaticity(p.cct_k);
    EXPECT_NEAR(xy.x(), p.x, 1.5e-3) << p.cct_k << " K";
    EXPECT_NEAR(xy.y(), p.y, 1.5e-3) << p.cct_k << " K";
  }
  const Eigen::Vector3d d65 = LinearSrgbOfChromaticity({0.3127, 0.3290});
  EXPECT_LT((d65 - Eigen::Vector3d::Ones()).cwiseAbs().maxCoeff(), 2e-3) << d65.transpose();
  // Warmer is redder: R/B falls as the temperature rises.
  double last_ratio = 1e9;
  for (double t = 2000; t <= 10000; t += 500) {
    const Eigen::Vector3d rgb = LinearSrgbOfChromaticity(PlanckianChromaticity(t));
    EXPECT_LT(rgb.x() / rgb.z(), last_ratio) << t << " K";
    last_ratio = rgb.x() / rgb.z();
  }
}

// Draws map uniformly in mired onto the range; white balancing keeps grey lights' total
// colour, leaves one colour for all lights unchanged, and leaves undrawn lights alone.
TEST(LightColour, TintLightsKeepsTheTotalAndOnlyTheDifferencesShow) {
  const LightingRealism lighting;  // 4000-6500 K.
  EXPECT_NEAR(LightCctK(lighting, 0.0), 6500.0, 1e-9);
  EXPECT_NEAR(LightCctK(lighting, 1.0), 4000.0, 1e-9);
  EXPECT_NEAR(LightCctK(lighting, 0.5), 1e6 / (0.5 * (1e6 / 6500.0 + 1e6 / 4000.0)), 1e-9);

  std::vector<LightSpec> lights(3);
  lights[0].diffuse = Eigen::Vector3d::Constant(0.55);
  lights[0].colour_draw = 1.0;  // Warm.
  lights[1].diffuse = Eigen::Vector3d::Constant(0.3);
  lights[1].colour_draw = 0.0;                         // Cool.
  lights[2].diffuse = Eigen::Vector3d::Constant(0.2);  // No draw.
  const std::vector<LightSpec> before = lights;
  TintLights(lighting, &lights);
  const Eigen::Vector3d total_before = before[0].diffuse + before[1].diffuse;
  const Eigen::Vector3d total_after = lights[0].diffuse + lights[1].diffuse;
  EXPECT_LT((total_after - total_before).cwiseAbs().maxCoeff(), 1e-12);
  std::printf("4000 K light beside a 6500 K one, white-balanced: R/B %.3f and %.3f\n",
              lights[0].diffuse.x() / lights[0].diffuse.z(),
              lights[1].diffuse.x() / lights[1].diffuse.z());
  EXPECT_GT(lights[0].diffuse.x() / lights[0].diffuse.z(), 1.1) << "the warm light is redder";
  EXPECT_LT(lights[1].diffuse.x() / lights[1].diffuse.z(), 0.9) << "the cool light is bluer";
  EXPECT_EQ(lights[2].diffuse, before[2].diffuse);
  EXPECT_EQ(lights[2].ambient, before[2].ambient);

  std::vector<LightSpec> same = before;
  same[1].colour_draw = same[0].colour_draw;
  TintLights(lighting, &same);
  for (int i = 0; i < 2; ++i) {
    EXPECT_LT((same[i].diffuse - before[i].diffuse).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((same[i].ambient - before[i].ambient).cwiseAbs().maxCoeff(), 1e-12);
  }
}

// In the world: with light_colour on, drawn lights get their colours in the rendered scene;
// off (or with no draw, as in every demo), the scene's lights are as given.
TEST(LightColour, TheWorldTintsDrawnLightsOnlyWhenTheEffectIsOn) {
  SceneDescription scene = LoadScene("default");
  ASSERT_GE(scene.lights.size(), 2u);
  scene.lights[0].colour_draw = 1.0;
  scene.lights[1].colour_draw = 0.0;
  WorldOptions on = IdealOptions();
  on.reality.lighting.light_colour = true;
  const World tinted(robot::DefaultRobotDescription(), scene, on);
  const World plain(robot::DefaultRobotDescription(), scene, IdealOptions());
  const World undrawn(robot::DefaultRobotDescription(), LoadScene("default"), on);
  const LightSpec& warm = tinted.scene().lights[0];
  EXPECT_GT(warm.diffuse.x() / warm.diffuse.z(), 1.1);
  EXPECT_EQ(plain.scene().lights[0].diffuse, scene.lights[0].diffuse);
  EXPECT_EQ(undrawn.scene().lights[0].diffuse, LoadScene("default").lights[0].diffuse);
  // MuJoCo got the tinted colour.
  const int light0 = mj_name2id(tinted.model(), mjOBJ_LIGHT, "light0");
  ASSERT_GE(light0, 0);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(tinted.model()->light_diffuse[3 * light0 + c], warm.diffuse[c], 1e-6);
  }
  RealityOptions bad;
  bad.lighting.light_cct_min_k = 7000.0;
  EXPECT_THROW(bad.Validate(), config::ConfigError);
}

// The robot's kinematic errors: the TCP is not where the nominal model puts it, by the size of
// an uncalibrated industrial arm (a millimetre, docs/reality-gap.md), the same for the same
// robot_seed whatever the session seed, and another robot for another robot_seed.
TEST(Reality, KinematicErrorsAreTheLabsAndMoveTheTcpByAboutAMillimetre) {
  WorldOptions ideal = IdealOptions();
  WorldOptions real = ideal;
  real.reality.robot.kinematic_errors = true;
  const auto nominal = MakeWorld(ideal);
  const auto robot1 = MakeWorld(real);
  real.seed = 7;  // Another session, the same robot.
  const auto robot1_again = MakeWorld(real);
  real.reality.robot_seed = 2;
  const auto robot2 = MakeWorld(real);

  const ArmJoints q =
      robot::DefaultRobotDescription().arm(Arm::kRight).home_rad + ArmJoints::Constant(0.1);
  const Pose X_nominal = nominal->TrueTcpPoseAtReading(Arm::kRight, q);
  const Pose X_1 = robot1->TrueTcpPoseAtReading(Arm::kRight, q);
  const double error_m = geometry::TranslationDistance(X_nominal, X_1);
  EXPECT_GT(error_m, 1e-4);
  EXPECT_LT(error_m, 5e-3);
  EXPECT_LT(geometry::TranslationDistance(X_1, robot1_again->TrueTcpPoseAtReading(Arm::kRight, q)),
            1e-12);
  EXPECT_GT(geometry::TranslationDistance(X_1, robot2->TrueTcpPoseAtReading(Arm::kRight, q)), 1e-4);
  // The size over configurations around home (docs/reality-gap.md quotes this line).
  std::vector<double> errors_mm;
  for (int k = 0; k < 20; ++k) {
    ArmJoints qk = robot::DefaultRobotDescription().arm(Arm::kRight).home_rad;
    for (int i = 0; i < robot::kArmDof; ++i) qk[i] += 0.5 * std::sin(1.7 * k + 2.3 * i);
    errors_mm.push_back(
        1e3 * geometry::TranslationDistance(nominal->TrueTcpPoseAtReading(Arm::kRight, qk),
                                            robot1->TrueTcpPoseAtReading(Arm::kRight, qk)));
  }
  std::sort(errors_mm.begin(), errors_mm.end());
  std::printf(
      "  robot_seed 1, right TCP vs the nominal model over 20 configurations: median %.2f mm, "
      "max %.2f mm\n",
      errors_mm[10], errors_mm.back());
  EXPECT_EQ(robot1->LabDescription(), robot1_again->LabDescription());
  EXPECT_NE(robot1->LabDescription(), robot2->LabDescription());
  // The zero offsets are in the readings: an arm set where the encoders read q reads q.
  robot1->ResetArm(Arm::kRight, q);
  EXPECT_LT((robot1->joint_state().q(Arm::kRight) - q).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT(robot1->joint_offsets(Arm::kRight).cwiseAbs().maxCoeff(), 1e-5);
  // ... and TrueTcpPoseAtReading of the current reading is the true TCP now.
  EXPECT_LT(geometry::TranslationDistance(robot1->TcpPoseInRobot(Arm::kRight),
                                          robot1->TrueTcpPoseAtReading(Arm::kRight, q)),
            1e-12);
}

TEST(Reality, ReadingsAreQuantisedAndNoisy) {
  WorldOptions o = IdealOptions(3);
  o.reality.robot.reading_errors = true;
  o.reality.robot.encoder_resolution_rad = 1e-4;
  o.reality.robot.reading_noise_sigma_rad = 1e-3;
  const auto world = MakeWorld(o);
  const robot::JointState a = world->joint_state();
  EXPECT_EQ(world->joint_state().q(Arm::kLeft), a.q(Arm::kLeft));  // One sample per instant.
  world->Advance(0.01);
  const robot::JointState b = world->joint_state();
  double largest_difference = 0.0;
  for (int i = 0; i < robot::kArmDof; ++i) {
    const double steps = a.q(Arm::kLeft)[i] / 1e-4;
    EXPECT_NEAR(steps, std::round(steps), 1e-6) << "joint " << i;
    largest_difference =
        std::max(largest_difference, std::abs(a.q(Arm::kLeft)[i] - b.q(Arm::kLeft)[i]));
  }
  EXPECT_GT(largest_difference, 1e-4);  // Two reads of an arm at rest differ by the noise.
}

// A target takes effect after the dead time: before it the arm holds still, after it moves.
TEST(Reality, ATargetTakesEffectAfterTheDeadTime) {
  WorldOptions o = IdealOptions();
  o.reality.robot.controller_dynamics = true;
  o.reality.robot.command_dead_time_s = 0.04;
  const auto world = MakeWorld(o);
  const ArmJoints q0 = world->joint_state().q(Arm::kRight);
  ArmJoints q1 = q0;
  q1[0] += 0.05;
  world->SetArmTarget(Arm::kRight, q1);
  world->Advance(0.03);
  EXPECT_LT(std::abs(world->joint_state().q(Arm::kRight)[0] - q0[0]), 2e-4);
  world->Advance(0.2);
  EXPECT_GT(world->joint_state().q(Arm::kRight)[0] - q0[0], 0.02);
  world->Advance(1.0);
  EXPECT_NEAR(world->joint_state().q(Arm::kRight)[0], q1[0], 2e-3);
}

// A frame's stamp is its age behind the clock, and it shows the world as it was then: the
// same image a world without frame age rendered at that earlier time.
TEST(Reality, AFrameShowsTheWorldAsItWasOneAgeAgo) {
  WorldOptions aged = IdealOptions();
  aged.reality.timing.frame_age = true;
  aged.reality.timing.wrist_frame_age_s = 0.1;
  const WorldOptions fresh = IdealOptions();
  const auto a = MakeWorld(aged);
  const auto b = MakeWorld(fresh);
  ArmJoints q = a->joint_state().q(Arm::kRight);
  q[0] += 0.3;
  // The arm moves over the control period after the command (0.1 s); both frames are taken
  // while it moves.
  for (World* w : {a.get(), b.get()}) w->SetArmTarget(Arm::kRight, q);
  b->Advance(0.02);
  const Capture then = b->CaptureCamera(1, false);
  b->Advance(0.1);
  const Capture now = b->CaptureCamera(1, false);
  a->Advance(0.12);
  const Capture old_frame = a->CaptureCamera(1, false);
  EXPECT_NEAR(old_frame.frame.stamp_s, a->time_s() - 0.1, 1e-9);
  EXPECT_NEAR(old_frame.frame.stamp_s, then.frame.stamp_s, 1e-9);
  EXPECT_EQ(cv::norm(old_frame.frame.rgb, then.frame.rgb, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(old_frame.frame.rgb, now.frame.rgb, cv::NORM_L1), 0.0);
}

// The intrinsics the controller is given carry the factory error; the images are rendered with
// the true ones. The error is the camera's (robot_seed), not the session's.
TEST(Reality, ReportedIntrinsicsCarryTheCamerasFactoryError) {
  WorldOptions o = IdealOptions(1);
  o.reality.cameras.intrinsics_error = true;
  const auto a = MakeWorld(o);
  o.seed = 9;
  const auto b = MakeWorld(o);
  for (int c = 0; c < a->num_cameras(); ++c) {
    const camera::Intrinsics reported = a->camera_intrinsics(c);
    const camera::Intrinsics truth = a->true_camera_intrinsics(c);
    EXPECT_GT(std::abs(reported.fx - truth.fx) + std::abs(reported.cx - truth.cx), 1e-3);
    EXPECT_LT(std::abs(reported.fx / truth.fx - 1.0), 0.06);  // Five sigma.
    EXPECT_EQ(reported.fx, b->camera_intrinsics(c).fx);
    EXPECT_EQ(reported.cy, b->camera_intrinsics(c).cy);
    EXPECT_EQ(a->CaptureCamera(c, false).frame.intrinsics.fx, reported.fx);
  }
}

// Exposure and white balance change between sessions (world seeds), not within one.
TEST(Reality, ExposureAndWhiteBalanceVaryBetweenSessions) {
  WorldOptions o = IdealOptions(1);
  o.reality.cameras.exposure_variation = true;
  const auto a = MakeWorld(o);
  o.seed = 2;
  const auto b = MakeWorld(o);
  const auto ideal = MakeWorld(IdealOptions(1));
  const cv::Scalar mean_a = cv::mean(a->CaptureCamera(0, false).frame.rgb);
  const cv::Scalar mean_a_again = cv::mean(a->CaptureCamera(0, false).frame.rgb);
  const cv::Scalar mean_b = cv::mean(b->CaptureCamera(0, false).frame.rgb);
  const cv::Scalar mean_ideal = cv::mean(ideal->CaptureCamera(0, false).frame.rgb);
  double session_change = 0.0;
  for (int ch = 0; ch < 3; ++ch) {
    EXPECT_EQ(mean_a[ch], mean_a_again[ch]);
    session_change = std::max(session_change, std::abs(mean_a[ch] - mean_b[ch]));
    // Within the configured ranges: gain 1 ± 0.15 times a channel factor 1 ± 0.05.
    EXPECT_LT(std::abs(mean_a[ch] / mean_ideal[ch] - 1.0), 0.15 * 1.05 + 0.05 + 0.02);
  }
  EXPECT_GT(session_change, 0.5);  // Grey levels.
}

// A camera moving during the exposure blurs its frame; at rest it does not.
TEST(Reality, MotionBlurSmearsAMovingCamerasFrame) {
  WorldOptions blurred = IdealOptions();
  blurred.reality.timing.motion_blur = true;
  blurred.reality.timing.exposure_s = 0.03;
  const auto a = MakeWorld(blurred);
  const auto b = MakeWorld(IdealOptions());
  const auto sharpness = [](const cv::Mat& rgb) {
    cv::Mat grey, lap;
    cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
    cv::Laplacian(grey, lap, CV_32F);
    return cv::norm(lap, cv::NORM_L2);
  };
  a->Advance(0.1);
  b->Advance(0.1);
  EXPECT_EQ(cv::norm(a->CaptureCamera(1, false).frame.rgb, b->CaptureCamera(1, false).frame.rgb,
                     cv::NORM_INF),
            0.0);
  ArmJoints q = a->joint_state().q(Arm::kRight);
  q[5] += 1.0;  // A fast wrist turn.
  for (World* w : {a.get(), b.get()}) w->SetArmTarget(Arm::kRight, q);
  a->Advance(0.05);
  b->Advance(0.05);
  EXPECT_LT(sharpness(a->CaptureCamera(1, false).frame.rgb),
            0.9 * sharpness(b->CaptureCamera(1, false).frame.rgb));
}

}  // namespace
}  // namespace odil::sim

namespace odil::sim {
namespace {

// Swings the left arm's first two joints through their ranges until it touches the right arm
// (held at home); returns the collision text, "" if none was found.
std::string SwingLeftArmIntoTheRight(World& world) {
  const robot::RobotDescription& d = world.robot_description();
  const robot::ArmDescription& left = d.arm(Arm::kLeft);
  for (double a = left.joints[0].lower_rad; a <= left.joints[0].upper_rad; a += 0.2) {
    for (double b = left.joints[1].lower_rad; b <= left.joints[1].upper_rad; b += 0.2) {
      ArmJoints q = left.home_rad;
      q[0] = a;
      q[1] = b;
      world.ResetArm(Arm::kLeft, q);
      world.Advance(0.004);
      if (!world.arm_collision().empty()) return world.arm_collision();
    }
  }
  return "";
}

TEST(Reality, ArmsThatTouchAreAnArmCollisionAndOnlyWithArmCollisionsOn) {
  WorldOptions o = IdealOptions();
  o.reality.hands.arm_collisions = true;
  const auto solid = MakeWorld(o);
  EXPECT_EQ(solid->arm_collision(), "");
  const std::string what = SwingLeftArmIntoTheRight(*solid);
  EXPECT_NE(what.find("the arms collided at t = "), std::string::npos) << what;
  EXPECT_NE(what.find("left/"), std::string::npos) << what;
  EXPECT_NE(what.find("right/"), std::string::npos) << what;
  const auto ghost = MakeWorld(IdealOptions());
  EXPECT_EQ(SwingLeftArmIntoTheRight(*ghost), "");
}

}  // namespace
}  // namespace odil::sim
