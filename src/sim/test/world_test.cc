// sim::World: the generated model, the position servo, cameras, masks and calibration error.

#include "odil/sim/world.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <opencv2/imgproc.hpp>

#include <array>
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "odil/camera/intrinsics.h"
#include "odil/config/yaml_node.h"
#include "odil/geometry/so3.h"
#include "odil/sim/mjcf.h"
#include "odil/sim/sim_robot.h"

namespace odil::sim {
namespace {

using geometry::Pose;
using robot::Arm;

WorldOptions NoiselessOptions() {
  WorldOptions o;
  o.sensor_noise = false;
  return o;
}

// One world shared by the read-only tests (building it costs ~0.5 s).
class WorldTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    world_ = new World(robot::DefaultRobotDescription(), LoadScene("default"), NoiselessOptions());
    world_->Advance(0.3);  // Objects settle.
  }
  static void TearDownTestSuite() {
    delete world_;
    world_ = nullptr;
  }
  static World* world_;
};
World* WorldTest::world_ = nullptr;

TEST_F(WorldTest, HasGlobalAndWristCameras) {
  ASSERT_EQ(world_->num_cameras(), 2);
  EXPECT_EQ(world_->camera_mount(0), robot::CameraMount::kEyeToHand);
  EXPECT_EQ(world_->camera_mount(1), robot::CameraMount::kEyeInHand);
  EXPECT_EQ(world_->camera_arm(1), Arm::kRight);
  EXPECT_EQ(world_->camera_intrinsics(0).width, 1280);
  EXPECT_EQ(world_->camera_intrinsics(0).height, 720);
  EXPECT_EQ(world_->camera_intrinsics(1).width, 848);
  EXPECT_EQ(world_->camera_intrinsics(1).height, 480);
  EXPECT_EQ(world_->CameraIndex("wrist"), 1);
  EXPECT_EQ(world_->CameraIndex("nope"), -1);
}

TEST_F(WorldTest, WristCameraIsRigidOnTheTcp) {
  // The true X_RC of the wrist camera equals X_RE * X_EC from the description.
  const Pose X_RE = world_->TcpPoseInRobot(Arm::kRight);
  const Pose X_EC = world_->robot_description().arm(Arm::kRight).cameras[0].X_tcp_camera;
  EXPECT_TRUE(world_->TrueCameraPoseInRobot(1).isApprox(X_RE * X_EC, 1e-9, 1e-9));
  EXPECT_TRUE(world_->TrueCameraExtrinsics(1).isApprox(X_EC, 1e-12, 1e-12));
  // The global camera's true pose is the scene's.
  EXPECT_TRUE(world_->TrueCameraPoseInRobot(0).isApprox(world_->scene().global_camera.X_RC, 1e-9,
                                                        1e-9));
}

TEST_F(WorldTest, CalibrationErrorHasTheConfiguredMagnitude) {
  const WorldOptions& o = world_->options();
  for (int i = 0; i < world_->num_cameras(); ++i) {
    const Pose delta = world_->TrueCameraExtrinsics(i).inverse() * world_->calibrated_extrinsics(i);
    const CalibrationError& e = world_->camera_mount(i) == robot::CameraMount::kEyeToHand
                                    ? o.global_calibration_error
                                    : o.wrist_calibration_error;
    EXPECT_NEAR(delta.translation().norm(), e.translation_m, 1e-12) << "camera " << i;
    EXPECT_NEAR(geometry::LogSO3(delta.rotation()).norm(), e.rotation_rad, 1e-12) << "camera " << i;
  }
}

// Depth lifted with the true camera pose lands on the geometry: the box top face is a plane at
// z = 0.08 m in R (box height), the table at z = 0.
TEST_F(WorldTest, RenderedDepthMatchesSceneGeometry) {
  constexpr double kDepthTolM = 1e-3;  // The bound before noise; measured ~1e-5.
  const Capture cap = world_->CaptureCamera(0, true);
  const Pose X_RC = world_->TrueCameraPoseInRobot(0);
  const Pose X_RO = world_->ObjectPose("box");
  int on_table = 0, on_box_top = 0;
  for (int v = 0; v < cap.frame.depth_m.rows; v += 7) {
    for (int u = 0; u < cap.frame.depth_m.cols; u += 7) {
      const float z = cap.frame.depth_m.at<float>(v, u);
      if (z <= 0.0f) continue;
      // The true intrinsics: the frame's carry the factory-calibration error (reality.cameras).
      const Eigen::Vector3d p_RQ = X_RC * camera::Lift(world_->true_camera_intrinsics(0), u, v, z);
      const Eigen::Vector3d p_OQ = X_RO.inverse() * p_RQ;
      const bool inside_box_xy = std::abs(p_OQ.x()) < 0.065 && std::abs(p_OQ.y()) < 0.045;
      if (cap.task_mask.at<unsigned char>(v, u) && inside_box_xy && p_OQ.z() > 0.075) {
        EXPECT_NEAR(p_OQ.z(), 0.08, kDepthTolM) << "box top at pixel " << u << "," << v;
        ++on_box_top;
      } else if (cap.object_ids.at<int>(v, u) < 0 && std::abs(p_RQ.z()) < 0.01 &&
                 std::abs(p_RQ.x() - 0.45) < 0.35 && std::abs(p_RQ.y()) < 0.55) {
        EXPECT_NEAR(p_RQ.z(), 0.0, kDepthTolM) << "table at pixel " << u << "," << v;
        ++on_table;
      }
    }
  }
  EXPECT_GT(on_box_top, 20);
  EXPECT_GT(on_table, 1000);
}

// Every pixel whose depth lifts onto the task box is in the mask, and no mask pixel is off it.
TEST_F(WorldTest, TaskMaskCoversExactlyTheTaskObject) {
  for (int cam = 0; cam < world_->num_cameras(); ++cam) {
    const Capture cap = world_->CaptureCamera(cam, true);
    const Pose X_RC = world_->TrueCameraPoseInRobot(cam);
    const Pose X_OR = world_->ObjectPose("box").inverse();
    int mask_px = 0, wrong = 0;
    for (int v = 0; v < cap.task_mask.rows; v += 3) {
      for (int u = 0; u < cap.task_mask.cols; u += 3) {
        const float z = cap.frame.depth_m.at<float>(v, u);
        if (z <= 0.0f) continue;
        const Eigen::Vector3d p_OQ =
            X_OR * (X_RC * camera::Lift(world_->true_camera_intrinsics(cam), u, v, z));
        // Within 2 mm of the box (half sizes 0.07 x 0.05 x 0.04, centre at z = 0.04).
        const bool on_box = std::abs(p_OQ.x()) < 0.072 && std::abs(p_OQ.y()) < 0.052 &&
                            p_OQ.z() > -0.002 && p_OQ.z() < 0.082;
        const bool in_mask = cap.task_mask.at<unsigned char>(v, u) != 0;
        mask_px += in_mask;
        // Edge pixels may straddle; count disagreements away from the box's silhouette.
        if (in_mask != on_box) ++wrong;
      }
    }
    EXPECT_GT(mask_px, 100) << "camera " << cam << ": the box should be visible";
    EXPECT_LT(wrong, mask_px / 50 + 3) << "camera " << cam;
  }
}

// Plain task objects (issue 21): the print goes, the shape and the look-alike's other colour stay.
TEST(World, PlainTaskObjectsLoseTheirPrint) {
  // The grey-level spread inside the task mask of the global camera's image, away from the
  // silhouette (eroded), where only the print (and shading between faces) varies.
  auto print_contrast = [](World& world) {
    const Capture cap = world.CaptureCamera(0, true);
    cv::Mat grey, inner;
    cv::cvtColor(cap.frame.rgb, grey, cv::COLOR_RGB2GRAY);
    cv::erode(cap.task_mask, inner, cv::Mat(), cv::Point(-1, -1), 3);
    // The share of those pixels on an intensity edge: a print is edges everywhere; a plain
    // object's only edges are the lines where two of its faces meet.
    cv::Mat laplacian, edges;
    cv::Laplacian(grey, laplacian, CV_32F);
    cv::compare(cv::abs(laplacian), 8.0, edges, cv::CMP_GT);
    edges &= inner;
    const int inside = cv::countNonZero(inner);
    return std::make_pair(static_cast<double>(cv::countNonZero(edges)) / std::max(1, inside),
                          inside);
  };
  SceneDescription scene = LoadScene("default");
  World printed(robot::DefaultRobotDescription(), scene, NoiselessOptions());
  WorldOptions plain_options = NoiselessOptions();
  plain_options.plain_task_objects = true;
  World plain(robot::DefaultRobotDescription(), scene, plain_options);
  const auto [printed_contrast, printed_px] = print_contrast(printed);
  const auto [plain_contrast, plain_px] = print_contrast(plain);
  ASSERT_GT(printed_px, 500);
  EXPECT_EQ(plain_px, printed_px) << "the same shape, the same pixels";
  // Measured: 0.44 printed, 0.02 plain.
  std::printf("edge share inside the task mask: printed %.3f, plain %.3f\n", printed_contrast,
              plain_contrast);
  EXPECT_GT(printed_contrast, 0.2);
  EXPECT_LT(plain_contrast, 0.1 * printed_contrast);
  EXPECT_NE(plain.LabDescription().find("plain task objects"), std::string::npos);
  EXPECT_EQ(printed.LabDescription().find("plain"), std::string::npos);
  // `print: none` on one object of a scene file does the same for that object alone.
  scene.objects[*scene.FindObject("box")].plain = true;
  World by_entry(robot::DefaultRobotDescription(), scene, NoiselessOptions());
  EXPECT_NEAR(print_contrast(by_entry).first, plain_contrast, 0.01);
}

// Hue turned by 150 degrees at the same value and saturation: red (0 deg) to 150 deg is
// (0, 1, 0.5); a grey moves by 0.45 in value, towards the other end.
TEST(Textures, LookalikeColourTurnsTheHueOrMovesAGrey) {
  EXPECT_LT(cv::norm(LookalikeColour({1.0, 0.0, 0.0}) - cv::Vec3d(0.0, 1.0, 0.5)), 1e-12);
  // Blue-ish (0.2, 0.4, 0.8): hue 220, value 0.8, chroma 0.6; at 10 deg: (0.8, 0.3, 0.2).
  EXPECT_LT(cv::norm(LookalikeColour({0.2, 0.4, 0.8}) - cv::Vec3d(0.8, 0.3, 0.2)), 1e-12);
  EXPECT_LT(cv::norm(LookalikeColour({0.8, 0.8, 0.75}) - cv::Vec3d(0.35, 0.35, 0.3)), 1e-12);
  EXPECT_LT(cv::norm(LookalikeColour({0.1, 0.1, 0.1}) - cv::Vec3d(0.55, 0.55, 0.55)), 1e-12);
  EXPECT_TRUE(LooksTheSameWhateverTheSeed(
      TextureSpec{TexturePattern::kUniform, 3, 64, 64, {0.1, 0.2, 0.3}}));
  EXPECT_FALSE(LooksTheSameWhateverTheSeed(TextureSpec{TexturePattern::kUniform, 3, 64, 64}));
  EXPECT_FALSE(
      LooksTheSameWhateverTheSeed(TextureSpec{TexturePattern::kLabel, 3, 64, 64, {0.1, 0.2, 0.3}}));
}

// A look-alike of an object drawn in given uniform colours (a user's plain jar) would be its
// identical twin whatever its seed: it is recoloured, and the global camera sees the difference.
TEST(World, ARecolouredLookalikeLooksOtherwise) {
  SceneDescription scene = LoadScene("default");
  ObjectInstance& box = scene.objects[*scene.FindObject("box")];
  for (MaterialSpec& m : box.object.materials) {
    m.texture.pattern = TexturePattern::kUniform;
    m.texture.base_rgb[0] = 0.16;
    m.texture.base_rgb[1] = 0.32;
    m.texture.base_rgb[2] = 0.78;
  }
  EXPECT_TRUE(LooksTheSameWhateverTheSeed(box));
  auto mean_in_mask = [&](bool recoloured, std::uint64_t seed_offset) {
    SceneDescription s = scene;
    ObjectInstance& b = s.objects[*s.FindObject("box")];
    b.recoloured = recoloured;
    b.texture_seed_offset = seed_offset;
    World world(robot::DefaultRobotDescription(), s, NoiselessOptions());
    const Capture cap = world.CaptureCamera(0, true);
    return cv::mean(cap.frame.rgb, cap.task_mask);
  };
  const cv::Scalar as_given = mean_in_mask(false, 0);
  const cv::Scalar other_seed = mean_in_mask(false, 1017);
  const cv::Scalar recoloured = mean_in_mask(true, 1017);
  std::printf(
      "mean RGB in the mask: as given (%.0f %.0f %.0f), another seed (%.0f %.0f %.0f), "
      "recoloured (%.0f %.0f %.0f)\n",
      as_given[0], as_given[1], as_given[2], other_seed[0], other_seed[1], other_seed[2],
      recoloured[0], recoloured[1], recoloured[2]);
  EXPECT_LT(cv::norm(as_given - other_seed), 3.0) << "another seed alone draws the twin";
  EXPECT_GT(cv::norm(as_given - recoloured), 60.0);
  // A printed object's look is its seed's: it is not a twin and stays as it is.
  const SceneDescription printed = LoadScene("default");
  EXPECT_FALSE(LooksTheSameWhateverTheSeed(printed.objects[*printed.FindObject("box")]));
}

TEST(World, PositionServoReachesTarget) {
  World world(robot::DefaultRobotDescription(), LoadScene("default"), NoiselessOptions());
  SimRobot robot(&world);
  const robot::ArmJoints q0 = robot.ReadJointState().q(Arm::kLeft);
  robot::ArmJoints target = q0;
  target[0] += 0.25;
  target[3] -= 0.2;
  target[6] += 0.4;
  constexpr double kTolRad = 2e-3;  // Servo steady-state error with gravity compensation.
  double reached_at = -1.0;
  for (int k = 0; k < 30; ++k) {  // 3 s at 10 Hz.
    robot.CommandJointTargets(Arm::kLeft, target);
    robot.WaitForNextPeriod();
    const double err = (robot.ReadJointState().q(Arm::kLeft) - target).cwiseAbs().maxCoeff();
    if (err < kTolRad && reached_at < 0) reached_at = world.time_s();
  }
  EXPECT_GT(reached_at, 0.0) << "never reached the target";
  EXPECT_LT(reached_at, 1.0) << "took too long";
  // The other arm held still.
  const robot::ArmJoints q_right = robot.ReadJointState().q(Arm::kRight);
  EXPECT_LT((q_right - world.robot_description().arm(Arm::kRight).home_rad).cwiseAbs().maxCoeff(),
            kTolRad);
}

TEST(World, ServoRespectsVelocityLimits) {
  World world(robot::DefaultRobotDescription(), LoadScene("default"), NoiselessOptions());
  SimRobot robot(&world);
  const double q0 = robot.ReadJointState().q(Arm::kRight)[0];
  robot::ArmJoints target = robot.ReadJointState().q(Arm::kRight);
  target[0] += 1.5;  // Far beyond one period at 3.14 rad/s.
  const double max_step = world.robot_description().max_velocity(Arm::kRight)[0] * 0.1;
  constexpr double kOvershootTol = 0.01;  // rad: servo lag may let one period catch up a little.
  double previous = q0;
  for (int k = 0; k < 12; ++k) {
    robot.CommandJointTargets(Arm::kRight, target);
    robot.WaitForNextPeriod();
    const double q = robot.ReadJointState().q(Arm::kRight)[0];
    EXPECT_LT(std::abs(q - previous), max_step + kOvershootTol) << "period " << k;
    previous = q;
  }
  EXPECT_NEAR(previous, q0 + 1.5, 5e-3);  // Reached within 12 periods (needs ~5).
}

TEST(World, GripperOpensAndCloses) {
  World world(robot::DefaultRobotDescription(), LoadScene("default"), NoiselessOptions());
  SimRobot robot(&world);
  robot.CommandGripper(Arm::kLeft, 0.0, 20.0);
  world.Advance(0.5);
  EXPECT_LT(robot.ReadJointState().gripper_opening_m[0], 1e-3);
  robot.CommandGripper(Arm::kLeft, 0.03, 20.0);
  world.Advance(0.5);
  EXPECT_NEAR(robot.ReadJointState().gripper_opening_m[0], 0.03, 1e-3);
}

TEST(World, WristCameraMovesWithTheArm) {
  World world(robot::DefaultRobotDescription(), LoadScene("default"), NoiselessOptions());
  const Pose before = world.TrueCameraPoseInRobot(1);
  const Capture img_before = world.CaptureCamera(1, false);
  robot::ArmJoints q = world.robot_description().arm(Arm::kRight).home_rad;
  q[0] += 0.2;
  world.ResetArm(Arm::kRight, q);
  const Pose after = world.TrueCameraPoseInRobot(1);
  EXPECT_GT(geometry::TranslationDistance(before, after), 0.02);
  const Capture img_after = world.CaptureCamera(1, false);
  EXPECT_GT(cv::norm(img_before.frame.rgb, img_after.frame.rgb, cv::NORM_L1) /
                img_before.frame.rgb.total(),
            5.0);
  // The global camera does not move.
  EXPECT_TRUE(world.TrueCameraPoseInRobot(0).isApprox(world.scene().global_camera.X_RC, 1e-9, 1e-9));
}

TEST(World, NoiseIsSeededAndAddsNoise) {
  WorldOptions noisy;
  noisy.seed = 5;
  World a(robot::DefaultRobotDescription(), LoadScene("default"), noisy);
  World b(robot::DefaultRobotDescription(), LoadScene("default"), noisy);
  World clean(robot::DefaultRobotDescription(), LoadScene("default"), NoiselessOptions());
  const cv::Mat da = a.CaptureCamera(1, false).frame.depth_m;
  const cv::Mat db = b.CaptureCamera(1, false).frame.depth_m;
  const cv::Mat dc = clean.CaptureCamera(1, false).frame.depth_m;
  EXPECT_EQ(cv::norm(da, db, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(da, dc, cv::NORM_L1), 0.0);
  EXPECT_TRUE(a.calibrated_extrinsics(0).isApprox(b.calibrated_extrinsics(0), 0, 0));
}

// odil task check's pose check: what an arm placed by ResetArm touches, without physics.
TEST(World, ArmContactsNameWhatTheArmTouchesAndSkipWhatItCarries) {
  World world(robot::DefaultRobotDescription(), LoadScene("default"), NoiselessOptions());
  EXPECT_TRUE(world.ArmContacts(Arm::kRight, {}).empty());  // At home it touches nothing.
  // The box moved into the right gripper: the fingers are inside it.
  world.SetObjectPose("box", world.TcpPoseInRobot(Arm::kRight));
  const std::vector<World::ArmContact> contacts = world.ArmContacts(Arm::kRight, {});
  ASSERT_FALSE(contacts.empty());
  for (const World::ArmContact& c : contacts) {
    EXPECT_EQ(c.geom.rfind("right/", 0), 0u) << c.geom;
    EXPECT_EQ(c.other_object, "box");
    EXPECT_GT(c.depth_m, 1e-4);
  }
  for (std::size_t i = 1; i < contacts.size(); ++i) {
    EXPECT_GE(contacts[i - 1].depth_m, contacts[i].depth_m);  // Deepest first.
  }
  EXPECT_TRUE(world.ArmContacts(Arm::kRight, {"box"}).empty());  // Carried: not a collision.
  EXPECT_TRUE(world.ArmContacts(Arm::kLeft, {}).empty());        // Not the left arm's.
  EXPECT_THROW((void)world.ArmContacts(Arm::kRight, {"no_such_object"}), std::invalid_argument);
}

TEST(World, ObjectPoseCanBeSet) {
  World world(robot::DefaultRobotDescription(), LoadScene("default"), NoiselessOptions());
  const Pose X_RO(geometry::RotZ(1.0), Eigen::Vector3d(0.35, 0.05, 0.0));
  world.SetObjectPose("box", X_RO);
  EXPECT_TRUE(world.ObjectPose("box").isApprox(X_RO, 1e-9, 1e-9));
  world.Advance(0.3);  // Rests on the table: barely moves.
  EXPECT_LT(geometry::TranslationDistance(world.ObjectPose("box"), X_RO), 2e-3);
  EXPECT_THROW(world.SetObjectPose("nope", X_RO), std::invalid_argument);
}

TEST(World, AMujocoWarningIsKeptAsThePhysicsProblem) {
  // Sound physics says nothing; an object thrown beyond MuJoCo's range (|qpos| > 1e10) makes
  // it warn ("bad qpos") and reset, which a trial must report as physics, never as a result.
  World world(robot::DefaultRobotDescription(), LoadScene("default"), NoiselessOptions());
  world.Advance(0.2);
  EXPECT_EQ(world.physics_problem(), "");
  world.SetObjectPose("box", Pose::FromTranslation(Eigen::Vector3d(1e11, 0.0, 0.0)));
  world.Advance(0.1);
  const std::string problem = world.physics_problem();
  EXPECT_NE(problem.find("MuJoCo warning at t = "), std::string::npos) << problem;
  EXPECT_NE(problem.find("QPOS"), std::string::npos) << problem;
  EXPECT_NE(problem.find("unstable"), std::string::npos) << problem;
  // The first problem stays the cause whatever follows.
  world.Advance(0.1);
  EXPECT_EQ(world.physics_problem(), problem);
}

// The contact capacity is sized for the scene (issue 20: a user's 92 resting contacts filled
// MuJoCo's default 100 and objects fell through the table); world.mjcf.nconmax / njmax set it.
TEST(World, ContactCapacityIsSizedForTheScene) {
  World world(robot::DefaultRobotDescription(), LoadScene("default"), NoiselessOptions());
  const ContactCapacity expected = ContactCapacityFor(world.model()->ngeom);
  EXPECT_EQ(world.model()->nconmax, expected.nconmax);
  EXPECT_EQ(world.model()->njmax, expected.njmax);
  EXPECT_GT(world.model()->nconmax, 100);                       // MuJoCo's default.
  EXPECT_GE(world.model()->njmax, 4 * world.model()->nconmax);  // Rows for every contact.
  WorldOptions set = NoiselessOptions();
  set.mjcf.nconmax = 1234;
  set.mjcf.njmax = 5678;
  World configured(robot::DefaultRobotDescription(), LoadScene("default"), set);
  EXPECT_EQ(configured.model()->nconmax, 1234);
  EXPECT_EQ(configured.model()->njmax, 5678);
}

// Issue 23: MuJoCo's compile errors named a line of the generated model, which the user never
// sees; they must name the object's file and the line in it.
TEST(World, CompileErrorsNameTheObjectFileAndLine) {
  SceneDescription scene = LoadScene("default");
  ASSERT_FALSE(scene.objects.empty());
  ObjectInstance& object = scene.objects.back();
  object.object.mjcf_fragment_path = "user/bad.xml";
  object.object.mjcf_fragment =
      "<geom name=\"${name}/a\" type=\"box\" size=\"0.01 0.01 0.01\"/>\n"
      "<geom name=\"${name}/b\" type=\"box\" size=\"0.01 0.01 0.01\"\n"
      "      material=\"no_such_material\"/>\n";
  try {
    World world(robot::DefaultRobotDescription(), scene, NoiselessOptions());
    FAIL() << "a fragment naming a missing material compiled";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("user/bad.xml:2: object '" + object.name +
                             "' (MJCF fragment) does not compile in MuJoCo: ",
                         0),
              0u)
        << what;
    EXPECT_NE(what.find("no_such_material"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;  // One line.
  }
  object.object.mjcf_fragment =
      "<geom name=\"${name}/a\" type=\"box\" size=\"0.01 0.01 0.01\"/>\n"
      "\n<geom name=\"${name}/b\" type=\"box\" bogus=\"1\" size=\"0.01 0.01 0.01\"/>\n";
  try {
    World world(robot::DefaultRobotDescription(), scene, NoiselessOptions());
    FAIL() << "a fragment with an unknown attribute compiled";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("user/bad.xml:3: ", 0), 0u) << e.what();
    EXPECT_NE(std::string(e.what()).find("bogus"), std::string::npos) << e.what();
  }
}

// Issue 23: MuJoCo's own error handler prints "Press Enter to exit", waits on stdin and writes
// MUJOCO_LOG.TXT into the working directory; the World's handlers throw instead, naming the
// error, and write nothing.
TEST(World, MujocoErrorsThrowAndWriteNoLogFile) {
  World world(robot::DefaultRobotDescription(), LoadScene("default"), NoiselessOptions());
  const std::filesystem::path here = std::filesystem::current_path();
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("odil_mujoco_error_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::filesystem::current_path(dir);
  std::string what;
  try {
    mju_error("a test of the handler");
  } catch (const std::runtime_error& e) {
    what = e.what();
  }
  std::filesystem::current_path(here);
  EXPECT_EQ(what, "MuJoCo error: a test of the handler");
  EXPECT_FALSE(std::filesystem::exists(dir / "MUJOCO_LOG.TXT"));
  std::filesystem::remove_all(dir);
}

// Issue 23: building a world takes seconds (textures, MuJoCo's compiler) and a Ctrl-C must be
// honoured within one, so a set stop flag ends the construction between its parts.
TEST(World, AStopFlagEndsItsConstructionBetweenTheParts) {
  const SceneDescription scene = LoadScene("default");
  std::atomic<bool> stop{true};
  EXPECT_THROW(GenerateWorldMjcf(robot::DefaultRobotDescription(), scene, MjcfOptions{}, &stop),
               WorldBuildInterrupted);
  WorldOptions options = NoiselessOptions();
  options.stop = &stop;
  try {
    World world(robot::DefaultRobotDescription(), scene, options);
    FAIL() << "a world was built with its stop flag set";
  } catch (const WorldBuildInterrupted& e) {
    EXPECT_STREQ(e.what(), "interrupted while the world was built");
  }
  // A flag that is not set changes nothing: the same model as without one.
  stop.store(false);
  const GeneratedModel with_flag =
      GenerateWorldMjcf(robot::DefaultRobotDescription(), scene, MjcfOptions{}, &stop);
  const GeneratedModel without =
      GenerateWorldMjcf(robot::DefaultRobotDescription(), scene, MjcfOptions{});
  EXPECT_EQ(with_flag.xml, without.xml);
  EXPECT_EQ(with_flag.files, without.files);
  World world(robot::DefaultRobotDescription(), scene, options);
  EXPECT_GT(world.model()->ngeom, 0);
}

// The source map's invariant: every fragment line of the generated model is that line of the
// fragment's file, with ${name} replaced.
TEST(World, TheSourceMapPointsAtTheFragmentsOwnLines) {
  const SceneDescription scene = LoadScene("default");
  const GeneratedModel model =
      GenerateWorldMjcf(robot::DefaultRobotDescription(), scene, MjcfOptions{});
  std::vector<std::string> xml_lines;
  std::istringstream in(model.xml);
  for (std::string line; std::getline(in, line);) xml_lines.push_back(line);
  int fragments = 0;
  for (const MjcfSourceSpan& span : model.spans) {
    ASSERT_GE(span.first_line, 1);
    ASSERT_LE(span.first_line + span.line_count - 1, static_cast<int>(xml_lines.size()));
    if (span.what != "MJCF fragment") continue;
    ++fragments;
    const ObjectInstance& object = scene.objects[*scene.FindObject(span.object)];
    EXPECT_FALSE(span.file.empty()) << span.object;
    std::istringstream fragment(object.object.mjcf_fragment);
    int k = 0;
    for (std::string line; std::getline(fragment, line); ++k) {
      for (std::size_t at; (at = line.find("${name}")) != std::string::npos;) {
        line.replace(at, 7, object.name);
      }
      ASSERT_LT(k, span.line_count) << span.object;
      EXPECT_EQ(xml_lines[span.first_line - 1 + k], line) << span.object << " line " << k + 1;
      EXPECT_EQ(model.DescribeLine(span.first_line + k), span.file + ":" + std::to_string(k + 1) +
                                                             ": object '" + span.object +
                                                             "' (MJCF fragment)");
    }
  }
  EXPECT_EQ(fragments, static_cast<int>(scene.objects.size()));
  EXPECT_EQ(model.DescribeLine(1), "");  // <mujoco ...>: odil's own line.
}

// --- Camera models from WorldOptions (docs/camera.md, "Changing the camera models") ---------

constexpr double kDegToRad = M_PI / 180.0;

/// Small cameras keep these worlds cheap to render (the defaults are 1280x720 and 848x480).
WorldOptions SmallCameras(bool noise) {
  WorldOptions o;
  o.sensor_noise = noise;
  o.seed = 11;
  o.cameras.d415.width = 640;
  o.cameras.d415.height = 360;
  o.cameras.d415.fovy_deg = 50.0;
  o.cameras.d405.width = 424;
  o.cameras.d405.height = 240;
  o.cameras.d405.fovy_deg = 65.0;
  return o;
}

/// The share of task-mask pixels whose depth, lifted with the frame's intrinsics and the true
/// camera pose, lands on the default scene's box (within 2 mm; half sizes 0.07 x 0.05 x 0.04,
/// centre at z = 0.04).
double ShareOfMaskOnTheBox(const World& world, int cam, const Capture& cap, int* mask_px) {
  const Pose X_RC = world.TrueCameraPoseInRobot(cam);
  const Pose X_OR = world.ObjectPose("box").inverse();
  int in_mask = 0, on_box = 0;
  for (int v = 0; v < cap.task_mask.rows; ++v) {
    for (int u = 0; u < cap.task_mask.cols; ++u) {
      const float z = cap.frame.depth_m.at<float>(v, u);
      if (z <= 0.0f || cap.task_mask.at<unsigned char>(v, u) == 0) continue;
      const Eigen::Vector3d p_OQ =
          X_OR * (X_RC * camera::Lift(world.true_camera_intrinsics(cam), u, v, z));
      ++in_mask;
      on_box += std::abs(p_OQ.x()) < 0.072 && std::abs(p_OQ.y()) < 0.052 && p_OQ.z() > -0.002 &&
                p_OQ.z() < 0.082;
    }
  }
  *mask_px = in_mask;
  return in_mask > 0 ? static_cast<double>(on_box) / in_mask : 0.0;
}

/// Width and height (px) of the box's silhouette predicted by K: the bounding rectangle of its
/// eight corners projected through the true camera pose.
Eigen::Vector2d ProjectedBoxSize(const World& world, int cam, const camera::Intrinsics& K) {
  const Pose X_CO = world.TrueCameraPoseInRobot(cam).inverse() * world.ObjectPose("box");
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e9), hi = -lo;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d p_OQ((i & 1) ? 0.07 : -0.07, (i & 2) ? 0.05 : -0.05,
                               (i & 4) ? 0.08 : 0.0);
    const Eigen::Vector2d uv = camera::Project(K, X_CO * p_OQ);
    lo = lo.cwiseMin(uv);
    hi = hi.cwiseMax(uv);
  }
  return hi - lo;
}

TEST(WorldCameras, DefaultsAreThePresets) {
  const CameraModels models;
  for (const char* name : {"d415", "d405"}) {
    const CameraModel preset = CameraModelByName(name);
    const CameraModel& m = models.ByName(name);
    EXPECT_EQ(m.name, name);
    EXPECT_EQ(m.width, preset.width) << name;
    EXPECT_EQ(m.height, preset.height) << name;
    EXPECT_EQ(m.fovy_deg, preset.fovy_deg) << name;
    EXPECT_EQ(m.depth_noise.baseline_m, preset.depth_noise.baseline_m) << name;
    EXPECT_EQ(m.depth_noise.quantization_m, preset.depth_noise.quantization_m) << name;
    EXPECT_EQ(m.rgb_noise.read_sigma, preset.rgb_noise.read_sigma) << name;
  }
  EXPECT_EQ(models.d415.width, 1280);
  EXPECT_EQ(models.d405.width, 848);
  EXPECT_NO_THROW(WorldOptions{}.Validate());
  std::string err;
  try {
    (void)models.ByName("d435");
  } catch (const std::invalid_argument& e) {
    err = e.what();
  }
  EXPECT_NE(err.find("unknown camera model 'd435'"), std::string::npos) << err;
}

// The configured size and field of view reach the MuJoCo camera, the intrinsics and the frames:
// the box's silhouette in the mask has the size its corners project to with the frame's
// intrinsics (not with the preset's field of view), and depth lifted with them lands on the box.
TEST(WorldCameras, ConfiguredModelsReachTheRenderedFrames) {
  const WorldOptions o = SmallCameras(/*noise=*/false);
  World world(robot::DefaultRobotDescription(), LoadScene("default"), o);
  world.Advance(0.3);  // Objects settle.
  const std::array<const CameraModel*, 2> models = {&o.cameras.d415, &o.cameras.d405};
  for (int cam = 0; cam < 2; ++cam) {
    const CameraModel& m = *models[cam];
    EXPECT_EQ(world.camera_model(cam).name, cam == 0 ? "d415" : "d405");
    // The rendering's intrinsics; the reported ones add the factory error (reality_test.cc).
    const camera::Intrinsics K = world.true_camera_intrinsics(cam);
    const camera::Intrinsics expected =
        camera::Intrinsics::FromFovY(m.width, m.height, m.fovy_deg * kDegToRad);
    EXPECT_EQ(K.width, m.width) << "camera " << cam;
    EXPECT_EQ(K.height, m.height) << "camera " << cam;
    EXPECT_DOUBLE_EQ(K.fx, expected.fx) << "camera " << cam;
    EXPECT_DOUBLE_EQ(K.fy, expected.fy) << "camera " << cam;
    EXPECT_DOUBLE_EQ(K.cx, expected.cx) << "camera " << cam;
    EXPECT_DOUBLE_EQ(K.cy, expected.cy) << "camera " << cam;
    const Capture cap = world.CaptureCamera(cam, true);
    EXPECT_EQ(cap.frame.rgb.cols, m.width) << "camera " << cam;
    EXPECT_EQ(cap.frame.rgb.rows, m.height) << "camera " << cam;
    EXPECT_EQ(cap.frame.depth_m.cols, m.width) << "camera " << cam;
    EXPECT_EQ(cap.frame.depth_m.rows, m.height) << "camera " << cam;
    EXPECT_EQ(cap.task_mask.cols, m.width) << "camera " << cam;
    EXPECT_EQ(cap.frame.intrinsics.fx, world.camera_intrinsics(cam).fx) << "camera " << cam;

    // Silhouette size: rasterisation and the mask's edge pixels are within ~1 px of the
    // projected rectangle; the preset's field of view (42.5 / 58 deg instead of 50 / 65) would
    // scale it by 1.2 / 1.18, i.e. > 8 px at these sizes.
    constexpr double kSizeTolPx = 2.5;
    const cv::Rect r = cv::boundingRect(cap.task_mask);
    const Eigen::Vector2d size = ProjectedBoxSize(world, cam, K);
    EXPECT_NEAR(r.width, size.x(), kSizeTolPx) << "camera " << cam;
    EXPECT_NEAR(r.height, size.y(), kSizeTolPx) << "camera " << cam;
    const camera::Intrinsics K_preset_fovy = camera::Intrinsics::FromFovY(
        m.width, m.height, CameraModelByName(m.name).fovy_deg * kDegToRad);
    const Eigen::Vector2d preset_size = ProjectedBoxSize(world, cam, K_preset_fovy);
    EXPECT_GT((preset_size - size).cwiseAbs().maxCoeff(), 4.0 * kSizeTolPx)
        << "camera " << cam << ": the check cannot tell the fields of view apart";
    std::printf(
        "  camera %d %dx%d fovy %.0f deg: box %dx%d px in the mask, %.1fx%.1f projected "
        "(%.1fx%.1f with the preset's fovy)\n",
        cam, m.width, m.height, m.fovy_deg, r.width, r.height, size.x(), size.y(), preset_size.x(),
        preset_size.y());

    constexpr double kMinShareOnBox = 0.95;  // Silhouette pixels may straddle the edge.
    int mask_px = 0;
    const double share = ShareOfMaskOnTheBox(world, cam, cap, &mask_px);
    EXPECT_GT(mask_px, 100) << "camera " << cam << ": the box should be visible";
    EXPECT_GT(share, kMinShareOnBox) << "camera " << cam << ", " << mask_px << " mask px";
  }
}

// Each noise switched off by its own parameter: read_sigma = shot_gain = 0 gives the noiseless
// RGB bit for bit; subpixel_sigma_px = 0 (and no quantisation) gives the true depth wherever the
// sensor reports one. The default parameters on the same world change both (the check can fail).
TEST(WorldCameras, ZeroNoiseParametersRemoveThatNoise) {
  World clean(robot::DefaultRobotDescription(), LoadScene("default"), SmallCameras(false));
  WorldOptions quiet = SmallCameras(true);
  quiet.cameras.d405.rgb_noise.read_sigma = 0.0;
  quiet.cameras.d405.rgb_noise.shot_gain = 0.0;
  quiet.cameras.d405.depth_noise.subpixel_sigma_px = 0.0;
  quiet.cameras.d405.depth_noise.quantization_m = 0.0;
  World zero(robot::DefaultRobotDescription(), LoadScene("default"), quiet);
  World noisy(robot::DefaultRobotDescription(), LoadScene("default"), SmallCameras(true));
  const camera::RgbdFrame c = clean.CaptureCamera(1, false).frame;
  const camera::RgbdFrame z = zero.CaptureCamera(1, false).frame;
  const camera::RgbdFrame n = noisy.CaptureCamera(1, false).frame;
  ASSERT_EQ(c.rgb.size(), z.rgb.size());

  EXPECT_EQ(cv::norm(c.rgb, z.rgb, cv::NORM_INF), 0.0) << "read_sigma = shot_gain = 0";
  const double rgb_noise =
      cv::norm(c.rgb, n.rgb, cv::NORM_L1) / static_cast<double>(c.rgb.total() * 3);
  EXPECT_GT(rgb_noise, 1.0) << "default RGB noise (σ ≈ 1.5-4.5 levels)";

  // Float round trip Z -> f B / Z -> f B / d: a few ulps of a float (~1e-7 relative).
  constexpr double kRelTol = 1e-5;
  int valid = 0, off_zero = 0, off_noisy = 0;
  for (int v = 0; v < c.depth_m.rows; ++v) {
    for (int u = 0; u < c.depth_m.cols; ++u) {
      const double truth = c.depth_m.at<float>(v, u);
      const double dz = z.depth_m.at<float>(v, u), dn = n.depth_m.at<float>(v, u);
      if (truth <= 0.0 || dz <= 0.0 || dn <= 0.0) continue;  // Shadows, holes, range gate.
      ++valid;
      off_zero += std::abs(dz - truth) > kRelTol * truth;
      off_noisy += std::abs(dn - truth) > kRelTol * truth;
    }
  }
  EXPECT_GT(valid, static_cast<int>(c.depth_m.total()) / 4);
  EXPECT_EQ(off_zero, 0) << "of " << valid << " valid depth pixels with subpixel_sigma_px = 0";
  EXPECT_GT(off_noisy, valid / 2) << "of " << valid << " with the default depth noise";
  std::printf(
      "  wrist %dx%d: %d valid depth px; default noise: mean |dRGB| %.2f levels, %d "
      "depth px off\n",
      c.depth_m.cols, c.depth_m.rows, valid, rgb_noise, off_noisy);
}

std::string ConfigErrorOf(const WorldOptions& o) {
  try {
    o.Validate();
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(WorldCameras, BadModelsAreRefusedNamingTheField) {
  WorldOptions o;
  o.cameras.d405.width = -1;
  EXPECT_NE(ConfigErrorOf(o).find("cameras.d405.width"), std::string::npos) << ConfigErrorOf(o);
  o = WorldOptions{};
  o.cameras.d415.height = 9000;
  EXPECT_NE(ConfigErrorOf(o).find("cameras.d415.height"), std::string::npos) << ConfigErrorOf(o);
  o = WorldOptions{};
  o.cameras.d415.fovy_deg = 180.0;
  EXPECT_NE(ConfigErrorOf(o).find("cameras.d415.fovy_deg"), std::string::npos) << ConfigErrorOf(o);
  o = WorldOptions{};
  o.cameras.d405.depth_noise.max_range_m = 0.05;  // Below min_range_m = 0.07.
  std::string err = ConfigErrorOf(o);
  EXPECT_NE(err.find("cameras.d405.depth_noise"), std::string::npos) << err;
  EXPECT_NE(err.find("max_range_m"), std::string::npos) << err;
  o = WorldOptions{};
  o.cameras.d415.rgb_noise.shot_gain = -0.1;
  err = ConfigErrorOf(o);
  EXPECT_NE(err.find("cameras.d415.rgb_noise"), std::string::npos) << err;
  EXPECT_NE(err.find("shot_gain"), std::string::npos) << err;
  // The World refuses them before building anything.
  o = WorldOptions{};
  o.cameras.d405.width = 8;
  EXPECT_THROW(World(robot::DefaultRobotDescription(), LoadScene("default"), o),
               config::ConfigError);
}

// --- Scenes as data ------------------------------------------------------------------------

class SceneFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("odil_scene_test_" + std::to_string(getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text) {
    const auto p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  std::filesystem::path dir_;
};

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST_F(SceneFiles, UserObjectWithoutRecompiling) {
  Write("peg.xml", "<geom name=\"${name}/g\" type=\"cylinder\" size=\"0.02 0.05\" pos=\"0 0 0.05\" "
                   "material=\"${name}/skin\" mass=\"0.1\"/>");
  Write("peg.yaml", "name: peg\nmjcf: peg.xml\nmaterials:\n  - {name: skin, pattern: checker}\n");
  const std::string scene = Write(
      "s.yaml",
      "name: mine\nbackground: {cube: false, pattern: uniform}\n"
      "table: {material: {cube: false, pattern: wood}}\n"
      "global_camera: {pose: {look_at: {eye: [1.0, 0, 0.6], target: [0.4, 0, 0]}}}\n"
      "objects:\n  - {name: peg1, file: peg.yaml, pose: {xyz: [0.4, 0.0, 0.0]}, task_object: true}\n");
  World world(robot::DefaultRobotDescription(), LoadScene(scene), NoiselessOptions());
  const Capture cap = world.CaptureCamera(0, true);
  EXPECT_GT(cv::countNonZero(cap.task_mask), 200);
}

TEST_F(SceneFiles, BadScenesNameTheProblem) {
  EXPECT_NE(ErrorOf([] { LoadScene("no_such_scene"); }).find("unknown scene 'no_such_scene'"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { LoadScene("/nonexistent/s.yaml"); }).find("not found"), std::string::npos);
  const std::string bad_yaml = Write("bad.yaml", "name: [unclosed\n");
  EXPECT_NE(ErrorOf([&] { LoadScene(bad_yaml); }).find("invalid YAML"), std::string::npos);
  const std::string typo = Write("typo.yaml", "name: x\nobjetcs: []\n");
  EXPECT_NE(ErrorOf([&] { LoadScene(typo); }).find("unknown key 'objetcs'"), std::string::npos);
  const std::string missing_obj = Write(
      "m.yaml", "name: x\nglobal_camera: {pose: {xyz: [1, 0, 1]}}\n"
                "objects:\n  - {name: a, file: nothere.yaml, pose: {xyz: [0.4, 0, 0]}}\n");
  const std::string e = ErrorOf([&] { LoadScene(missing_obj); });
  EXPECT_NE(e.find("objects[0].file"), std::string::npos) << e;
  EXPECT_NE(e.find("nothere.yaml"), std::string::npos) << e;
  // A fragment MuJoCo rejects: the error carries MuJoCo's message.
  Write("broken.xml", "<geom name=\"${name}/g\" type=\"boxx\" size=\"0.1\"/>");
  Write("broken.yaml", "name: broken\nmjcf: broken.xml\n");
  const std::string s = Write(
      "b.yaml", "name: x\nglobal_camera: {pose: {xyz: [1, 0, 1]}}\n"
                "objects:\n  - {name: a, file: broken.yaml, pose: {xyz: [0.4, 0, 0]}}\n");
  const std::string m = ErrorOf([&] {
    World w(robot::DefaultRobotDescription(), LoadScene(s), NoiselessOptions());
  });
  EXPECT_NE(m.find("does not compile"), std::string::npos) << m;
  // A fragment that is a folder or a device is refused, not read as empty or forever.
  for (const std::string& fragment : {dir_.string(), std::string("/dev/zero")}) {
    const std::string object = Write("dev.yaml", "name: dev\nmjcf: " + fragment + "\n");
    const std::string error = ErrorOf([&] { LoadObject(object); });
    EXPECT_NE(error.find("not a regular file"), std::string::npos) << fragment << ": " << error;
    EXPECT_NE(error.find(fragment), std::string::npos) << error;
  }
}

TEST(Scene, LookAtPointsTheOpticalAxisAtTheTarget) {
  const Eigen::Vector3d eye(1.0, -0.3, 0.7), target(0.4, 0.0, 0.1);
  const Pose X = LookAt(eye, target);
  const Eigen::Vector3d p_C = X.inverse() * target;
  EXPECT_NEAR(p_C.x(), 0.0, 1e-12);
  EXPECT_NEAR(p_C.y(), 0.0, 1e-12);
  EXPECT_GT(p_C.z(), 0.0);
  // Image "down" (y) points down in the world.
  EXPECT_LT(X.rotation_matrix().col(1).z(), 0.0);
}

}  // namespace
}  // namespace odil::sim
