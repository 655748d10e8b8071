#include "odil/kinematics/arm_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <limits>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>

#include "odil/geometry/so3.h"
#include "odil/robot/description.h"
#include "odil/sim/world.h"

namespace odil::kinematics {
namespace {

using geometry::Pose;
using robot::Arm;
using robot::ArmJoints;
using robot::kArmDof;

// FK against MuJoCo and KDL: the same chain evaluated by independent code, so the residual is
// rounding only. Measured 4e-16 m against KDL; against MuJoCo 1.2e-15 m and 3e-13 rad (the
// generated MJCF writes the wrist camera's xyaxes with 12 significant digits). 1e-9 (the
// brief's bound) keeps ample margin while a wrong frame convention or a swapped joint order is
// off by centimetres.
constexpr double kFkTolerance = 1e-9;  // m and rad
// Jacobian vs central differences with step h = 1e-6 rad: truncation ~h² |d³x/dq³| ~ 1e-12 plus
// rounding ~1e-16 / h = 1e-10; measured <= 3e-10. A wrong column or sign is off by ~0.1.
constexpr double kFiniteDifferenceStep = 1e-6;  // rad
constexpr double kJacobianFiniteDifferenceTolerance = 1e-8;
// Our Jacobian against KDL's ChainJntToJacSolver: rounding only (measured 9e-16).
constexpr double kJacobianKdlTolerance = 1e-12;
constexpr int kRandomConfigurations = 60;  // The brief asks for >= 50.

robot::RobotDescription Description() { return robot::DefaultRobotDescription(); }

ArmJoints RandomJoints(const ArmModel& model, std::mt19937_64& rng) {
  ArmJoints q;
  for (int i = 0; i < kArmDof; ++i) {
    std::uniform_real_distribution<double> u(model.lower_limits()[i], model.upper_limits()[i]);
    q[i] = u(rng);
  }
  return q;
}

// An empty scene: the robot and the table only (no objects needed for kinematics).
sim::SceneDescription EmptyScene() {
  sim::SceneDescription scene;
  scene.name = "kinematics_test";
  scene.description = "robot only";
  return scene;
}

class FkVsMujoco : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // The ideal world: the nominal model must be MuJoCo's robot exactly; the realistic world's
    // kinematic errors (reality.robot) are measured in sim/test/reality_test.cc.
    sim::WorldOptions options;
    options.reality = sim::RealityOptions::Ideal();
    world_ = std::make_unique<sim::World>(Description(), EmptyScene(), options);
  }
  static void TearDownTestSuite() { world_.reset(); }
  static std::unique_ptr<sim::World> world_;
};
std::unique_ptr<sim::World> FkVsMujoco::world_;

void ExpectPoseNear(const Pose& actual, const Pose& expected, double tolerance,
                    const std::string& what) {
  EXPECT_LT(geometry::TranslationDistance(actual, expected), tolerance) << what;
  EXPECT_LT(geometry::RotationDistance(actual, expected), tolerance) << what;
}

TEST_F(FkVsMujoco, LinksTcpAndWristCameraMatchMujoco) {
  const robot::RobotDescription description = Description();
  constexpr std::uint64_t kSeed = 20240601;
  std::mt19937_64 rng(kSeed);
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    const ArmModel model = ArmModel::FromDescription(description, arm);
    const std::string prefix = robot::ToString(arm);
    // The world's wrist camera of this arm, if any.
    int world_camera = -1;
    int model_camera = -1;
    for (int c = 0; c < world_->num_cameras(); ++c) {
      if (world_->camera_mount(c) == robot::CameraMount::kEyeInHand &&
          world_->camera_arm(c) == arm) {
        world_camera = c;
        model_camera = model.CameraIndex(world_->camera_name(c));
      }
    }
    EXPECT_EQ(model.num_cameras(), world_camera >= 0 ? 1 : 0) << prefix;
    for (int k = 0; k < kRandomConfigurations; ++k) {
      const ArmJoints q = RandomJoints(model, rng);
      SCOPED_TRACE("seed " + std::to_string(kSeed) + ", " + prefix + " arm, sample " +
                   std::to_string(k));
      world_->ResetArm(arm, q);
      for (int link = 1; link <= kArmDof; ++link) {
        const std::string body = prefix + "/link" + std::to_string(link);
        ExpectPoseNear(model.LinkPose(link, q), world_->BodyPoseInRobot(body), kFkTolerance, body);
      }
      const robot::GripperDescription& gripper = description.arm(arm).gripper;
      ExpectPoseNear(model.LinkPose(kArmDof, q) * gripper.X_flange_gripper,
                     world_->BodyPoseInRobot(prefix + "/gripper"), kFkTolerance, "gripper");
      ExpectPoseNear(model.TcpPose(q), world_->TcpPoseInRobot(arm), kFkTolerance, "tcp");
      if (world_camera >= 0) {
        ASSERT_GE(model_camera, 0);
        const Pose X_RC_true = world_->TrueCameraPoseInRobot(world_camera);
        ExpectPoseNear(model.MountedCameraPose(q, model_camera), X_RC_true, kFkTolerance,
                       "camera chain");
        ExpectPoseNear(model.CameraPose(q, world_->TrueCameraExtrinsics(world_camera)), X_RC_true,
                       kFkTolerance, "X_RE * X_EC");
      }
    }
  }
}

TEST(ArmModel, FkAndJacobianMatchKdlSolvers) {
  constexpr std::uint64_t kSeed = 7;
  std::mt19937_64 rng(kSeed);
  const ArmModel model = ArmModel::FromDescription(Description(), Arm::kRight);
  ASSERT_EQ(model.tcp_chain().getNrOfJoints(), static_cast<unsigned>(kArmDof));
  ASSERT_EQ(model.tcp_chain().getNrOfSegments(), static_cast<unsigned>(kArmDof + 1));
  KDL::ChainFkSolverPos_recursive fk(model.tcp_chain());
  KDL::ChainFkSolverPos_recursive camera_fk(model.camera_chain(0));
  KDL::ChainJntToJacSolver jac(model.tcp_chain());
  for (int k = 0; k < kRandomConfigurations; ++k) {
    SCOPED_TRACE("seed " + std::to_string(kSeed) + ", sample " + std::to_string(k));
    const ArmJoints q = RandomJoints(model, rng);
    KDL::JntArray q_kdl(kArmDof);
    q_kdl.data = q;
    KDL::Frame F;
    ASSERT_GE(fk.JntToCart(q_kdl, F), 0);
    Eigen::Matrix3d R;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) R(r, c) = F.M(r, c);
    }
    ExpectPoseNear(model.TcpPose(q), Pose(R, Eigen::Vector3d(F.p.x(), F.p.y(), F.p.z())),
                   kFkTolerance, "tcp vs KDL");
    for (int link = 1; link <= kArmDof; ++link) {
      ASSERT_GE(fk.JntToCart(q_kdl, F, link), 0);
      EXPECT_LT((model.LinkPose(link, q).translation() - Eigen::Vector3d(F.p.x(), F.p.y(), F.p.z()))
                    .norm(),
                kFkTolerance)
          << "link " << link;
    }
    ASSERT_GE(camera_fk.JntToCart(q_kdl, F), 0);
    EXPECT_LT(
        (model.MountedCameraPose(q).translation() - Eigen::Vector3d(F.p.x(), F.p.y(), F.p.z()))
            .norm(),
        kFkTolerance);
    KDL::Jacobian J_kdl(kArmDof);
    ASSERT_GE(jac.JntToJac(q_kdl, J_kdl), 0);
    EXPECT_LT((model.Jacobian(q) - J_kdl.data).cwiseAbs().maxCoeff(), kJacobianKdlTolerance);
  }
}

TEST(ArmModel, JacobianMatchesCentralDifferences) {
  constexpr std::uint64_t kSeed = 11;
  std::mt19937_64 rng(kSeed);
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    const ArmModel model = ArmModel::FromDescription(Description(), arm);
    for (int k = 0; k < kRandomConfigurations; ++k) {
      SCOPED_TRACE("seed " + std::to_string(kSeed) + ", sample " + std::to_string(k));
      const ArmJoints q = RandomJoints(model, rng);
      const ArmJacobian J = model.Jacobian(q);
      ArmJacobian J_fd;
      for (int i = 0; i < kArmDof; ++i) {
        ArmJoints qp = q, qm = q;
        qp[i] += kFiniteDifferenceStep;
        qm[i] -= kFiniteDifferenceStep;
        const Pose Xp = model.TcpPose(qp);
        const Pose Xm = model.TcpPose(qm);
        J_fd.block<3, 1>(0, i) =
            (Xp.translation() - Xm.translation()) / (2.0 * kFiniteDifferenceStep);
        // ω from R(q + h) R(q - h)ᵀ = Exp(2h ω).
        J_fd.block<3, 1>(3, i) = geometry::LogSO3(Xp.rotation() * Xm.rotation().conjugate()) /
                                 (2.0 * kFiniteDifferenceStep);
      }
      EXPECT_LT((J - J_fd).cwiseAbs().maxCoeff(), kJacobianFiniteDifferenceTolerance)
          << "J =\n"
          << J << "\nJ_fd =\n"
          << J_fd;
    }
  }
}

TEST(ArmModel, CameraPoseComposesExtrinsics) {
  const ArmModel model = ArmModel::FromDescription(Description(), Arm::kRight);
  const ArmJoints q = model.home();
  const Pose X_EC(geometry::RotX(0.3), Eigen::Vector3d(0.01, -0.02, 0.03));
  ExpectPoseNear(model.CameraPose(q, X_EC), model.TcpPose(q) * X_EC, 1e-15, "X_RE * X_EC");
  EXPECT_EQ(model.camera_name(0), "wrist");
  EXPECT_EQ(model.CameraIndex("wrist"), 0);
  EXPECT_EQ(model.CameraIndex("nope"), -1);
  ExpectPoseNear(model.MountedCameraPose(q, 0),
                 model.CameraPose(q, model.described_camera_extrinsics(0)), kFkTolerance,
                 "camera chain vs composition");
}

TEST(ArmModel, LimitsComeFromTheDescription) {
  const robot::RobotDescription description = Description();
  const ArmModel model = ArmModel::FromDescription(description, Arm::kLeft);
  EXPECT_EQ(model.lower_limits(), description.lower_limits(Arm::kLeft));
  EXPECT_EQ(model.upper_limits(), description.upper_limits(Arm::kLeft));
  EXPECT_EQ(model.max_velocity(), description.max_velocity(Arm::kLeft));
  EXPECT_EQ(model.max_acceleration(), description.max_acceleration(Arm::kLeft));
  EXPECT_TRUE(model.WithinLimits(model.lower_limits()));
  EXPECT_TRUE(model.WithinLimits(model.upper_limits()));
  EXPECT_TRUE(model.WithinLimits(model.home()));
  ArmJoints q = model.upper_limits();
  q[3] += 1e-3;
  EXPECT_FALSE(model.WithinLimits(q));
  EXPECT_TRUE(model.WithinLimits(q, 2e-3));
  EXPECT_EQ(model.ClampToLimits(q), model.upper_limits());
  q = model.home();
  q[5] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(model.WithinLimits(q));
}

TEST(ArmModel, NonFiniteJointsThrowNamingTheJoint) {
  const ArmModel model = ArmModel::FromDescription(Description(), Arm::kRight);
  ArmJoints q = model.home();
  q[2] = std::numeric_limits<double>::quiet_NaN();
  try {
    (void)model.TcpPose(q);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("joint 3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("TcpPose"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)model.Jacobian(q), std::invalid_argument);
  EXPECT_THROW((void)model.LinkPose(4, q), std::invalid_argument);
  EXPECT_THROW((void)model.CameraPose(q, Pose()), std::invalid_argument);
  EXPECT_THROW((void)model.MountedCameraPose(q), std::invalid_argument);
  q[2] = std::numeric_limits<double>::infinity();
  EXPECT_THROW((void)model.TcpPose(q), std::invalid_argument);
}

TEST(ArmModel, RejectsDescriptionsItCannotModel) {
  robot::RobotDescription description = Description();
  description.arms[robot::Index(Arm::kLeft)].joints[4].axis = Eigen::Vector3d::Zero();
  EXPECT_THROW(ArmModel::FromDescription(description, Arm::kLeft), std::invalid_argument);
  EXPECT_NO_THROW(ArmModel::FromDescription(description, Arm::kRight));
  description = Description();
  description.arms[robot::Index(Arm::kRight)].joints.pop_back();
  EXPECT_THROW(ArmModel::FromDescription(description, Arm::kRight), std::invalid_argument);
  description = Description();
  std::swap(description.arms[0].joints[1].lower_rad, description.arms[0].joints[1].upper_rad);
  EXPECT_THROW(ArmModel::FromDescription(description, Arm::kLeft), std::invalid_argument);
}

TEST(ArmModel, ReachBoundHoldsForEveryConfiguration) {
  constexpr std::uint64_t kSeed = 3;
  std::mt19937_64 rng(kSeed);
  const ArmModel model = ArmModel::FromDescription(Description(), Arm::kRight);
  double farthest = 0.0;
  for (int k = 0; k < 2000; ++k) {
    const ArmJoints q = RandomJoints(model, rng);
    farthest = std::max(farthest, (model.TcpPose(q).translation() - model.shoulder_R()).norm());
  }
  EXPECT_LE(farthest, model.reach_bound_m());
  // Not vacuous: the bound is within ~25% of what the arm really reaches.
  EXPECT_GT(farthest, 0.75 * model.reach_bound_m()) << "seed " << kSeed;
}

}  // namespace
}  // namespace odil::kinematics
