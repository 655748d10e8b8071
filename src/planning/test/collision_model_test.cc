#include "odil/planning/collision_model.h"

#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "odil/kinematics/ik.h"
#include "odil/planning/motion_planner.h"

namespace odil::planning {
namespace {

using robot::Arm;
using robot::ArmJoints;

class CollisionModelTest : public ::testing::Test {
 protected:
  CollisionModelTest() : description_(robot::DefaultRobotDescription()), model_(description_) {}
  ArmJoints Home(Arm arm) const { return description_.arm(arm).home_rad; }
  robot::RobotDescription description_;
  CollisionModel model_;
};

TEST_F(CollisionModelTest, HomeIsCollisionFree) {
  CollisionPair pair;
  EXPECT_FALSE(model_.InCollision(Home(Arm::kLeft), Home(Arm::kRight), &pair))
      << pair.a << " / " << pair.b;
  EXPECT_GT(model_.num_disabled_pairs(), 0);
  EXPECT_EQ(model_.RobotShapeNames().size(), 1u + 2 * (7 + 3) + 1);  // Torso, links, gripper, cam.
}

// Home TCP pose moved to a new position (same orientation), solved by IK from home.
robot::ArmJoints Reach(const CollisionModel& model, Arm arm, const robot::ArmJoints& home,
                       const Eigen::Vector3d& p_RE) {
  const geometry::Pose X_home = model.arm_model(arm).TcpPose(home);
  const kinematics::IkSolver ik(model.arm_model(arm));
  const kinematics::IkResult r = ik.Solve(geometry::Pose(X_home.rotation(), p_RE), home, {});
  EXPECT_TRUE(r.ok()) << r.message;
  return r.q;
}

TEST_F(CollisionModelTest, TableObstacleIsHit) {
  model_.AddTable({0.45, 0.0}, {0.8, 1.2});
  EXPECT_FALSE(model_.InCollision(Home(Arm::kLeft), Home(Arm::kRight)));
  // TCP 10 cm above the table: free. At the table surface the pads (2.5 cm below the TCP)
  // are inside it.
  const ArmJoints above = Reach(model_, Arm::kRight, Home(Arm::kRight), {0.4, -0.25, 0.10});
  CollisionPair pair;
  EXPECT_FALSE(model_.InCollision(Home(Arm::kLeft), above, &pair)) << pair.a << " / " << pair.b;
  const ArmJoints into = Reach(model_, Arm::kRight, Home(Arm::kRight), {0.4, -0.25, 0.0});
  ASSERT_TRUE(model_.InCollision(Home(Arm::kLeft), into, &pair));
  EXPECT_EQ(pair.b, "table") << pair.a;
  model_.RemoveObstacle("table");
  EXPECT_FALSE(model_.InCollision(Home(Arm::kLeft), into));
}

TEST_F(CollisionModelTest, ArmsCollideWhenTheyMeet) {
  // The right TCP where the left TCP is: the grippers overlap.
  const Eigen::Vector3d p_left = model_.arm_model(Arm::kLeft).TcpPose(Home(Arm::kLeft)).translation();
  const ArmJoints q = Reach(model_, Arm::kRight, Home(Arm::kRight), p_left);
  CollisionPair pair;
  ASSERT_TRUE(model_.InCollision(Home(Arm::kLeft), q, &pair));
  const bool left_and_right = (pair.a.rfind("left/", 0) == 0 && pair.b.rfind("right/", 0) == 0) ||
                              (pair.a.rfind("right/", 0) == 0 && pair.b.rfind("left/", 0) == 0);
  EXPECT_TRUE(left_and_right) << pair.a << " / " << pair.b;
}

TEST_F(CollisionModelTest, OnlyTheMovingArmsContactsCountForIt) {
  // Random right-arm configurations until one collides with itself only (e.g. a folded elbow):
  // that contact blocks nothing the left arm does, so InCollisionFor(left) ignores it, while
  // InCollisionFor(right) and InCollision report it.
  std::mt19937_64 rng(5);
  const kinematics::ArmModel& right = model_.arm_model(Arm::kRight);
  int found = 0;
  for (int trial = 0; trial < 20000 && found < 3; ++trial) {
    ArmJoints q;
    for (int i = 0; i < robot::kArmDof; ++i) {
      q[i] = std::uniform_real_distribution<double>(right.lower_limits()[i],
                                                    right.upper_limits()[i])(rng);
    }
    CollisionPair pair;
    if (!model_.InCollision(Home(Arm::kLeft), q, &pair)) continue;
    if (pair.a.rfind("right/", 0) != 0 || pair.b.rfind("right/", 0) != 0) continue;
    ++found;
    EXPECT_FALSE(model_.InCollisionFor(Arm::kLeft, Home(Arm::kLeft), q, &pair))
        << pair.a << " / " << pair.b;
    EXPECT_TRUE(model_.InCollisionFor(Arm::kRight, Home(Arm::kLeft), q));
  }
  EXPECT_EQ(found, 3) << "no right-arm self-collision found to test with";
  // Contacts between the arms count for either arm.
  const Eigen::Vector3d p_left = model_.arm_model(Arm::kLeft).TcpPose(Home(Arm::kLeft)).translation();
  const ArmJoints q_meet = Reach(model_, Arm::kRight, Home(Arm::kRight), p_left);
  EXPECT_TRUE(model_.InCollisionFor(Arm::kLeft, Home(Arm::kLeft), q_meet));
  EXPECT_TRUE(model_.InCollisionFor(Arm::kRight, Home(Arm::kLeft), q_meet));
}

TEST_F(CollisionModelTest, AllowedGripperContact) {
  const geometry::Pose X_RE = model_.arm_model(Arm::kRight).TcpPose(Home(Arm::kRight));
  model_.SetBox({"part", X_RE, Eigen::Vector3d(0.01, 0.01, 0.01)});  // Between the pads.
  CollisionPair pair;
  model_.SetGripperOpening(Arm::kRight, 0.0);  // Pads closed onto it.
  EXPECT_TRUE(model_.InCollision(Home(Arm::kLeft), Home(Arm::kRight), &pair));
  model_.AllowGripperContact(Arm::kRight, "part");
  EXPECT_FALSE(model_.InCollision(Home(Arm::kLeft), Home(Arm::kRight), &pair))
      << pair.a << " / " << pair.b;
  model_.RemoveObstacle("part");
  EXPECT_THROW(model_.SetBox({"bad", geometry::Pose(), Eigen::Vector3d(0, 1, 1)}),
               std::invalid_argument);
}

// A configuration of uncover_scissor's demo (task file before the fix): the right arm at the
// bottleneck, the left at its first stabilize key pose. MuJoCo's own collider, with the two
// geoms' collision enabled and a margin (a probe, see docs/tasks.md), measured these distances
// between the simulated geoms; the unpadded model must agree, so its shapes and link frames are
// the simulation's (both are built from the robot description).
const ArmJoints kScissorLeft = (ArmJoints() << 0.8312, 0.2703, -0.2701, 0.3652, 1.9348, 0.3590,
                                -1.6587).finished();
const ArmJoints kScissorRight = (ArmJoints() << -0.0673, 0.1394, -0.1648, 0.5337, -1.6574,
                                 0.5810, -1.4765).finished();
// MuJoCo and FCL agreed to 0.1 mm (the joint values above are rounded to 1e-4 rad, which moves
// the wrist by up to ~0.1 mm); 0.5 mm is the tolerance.
constexpr double kMujocoAgreementM = 0.0005;

TEST_F(CollisionModelTest, DistancesAgreeWithTheSimulatedGeoms) {
  CollisionModelOptions unpadded;
  unpadded.padding_m = 0.0;
  const CollisionModel model(description_, unpadded);
  struct Measured {
    const char* a;
    const char* b;
    double mujoco_m;
  };
  for (const Measured& m : {Measured{"left/link5", "right/wrist_housing", 0.0014},
                            Measured{"left/link5", "right/link6", 0.0658},
                            Measured{"left/link4", "right/wrist_housing", 0.0609},
                            Measured{"left/link6", "right/link7", 0.0609}}) {
    EXPECT_NEAR(model.Distance(m.a, m.b, kScissorLeft, kScissorRight), m.mujoco_m,
                kMujocoAgreementM)
        << m.a << " / " << m.b;
  }
  // The wrist (link 6) was inside the housing in MuJoCo (7 mm deep): overlap, distance 0.
  EXPECT_EQ(model.Distance("left/link6", "right/wrist_housing", kScissorLeft, kScissorRight), 0.0);
  // Padding shrinks a capsule-capsule distance by exactly twice padding_m.
  const double padding = CollisionModelOptions().padding_m;
  EXPECT_NEAR(model_.Distance("left/link5", "right/link6", kScissorLeft, kScissorRight),
              model.Distance("left/link5", "right/link6", kScissorLeft, kScissorRight) -
                  2.0 * padding,
              1e-9);
  EXPECT_THROW(model.Distance("left/link9", "right/link6", kScissorLeft, kScissorRight),
               std::invalid_argument);
}

// uncover_scissor's left stabilize key poses (assets/tasks/uncover_scissor.yaml, scissors at
// (0.40, 0.06) turned -90 deg, the key poses in their frame) with the right arm at the
// bottleneck: the pregrasp and grasp the task file holds now are reachable by a collision-free
// plan from home, clear of the right wrist by more than the padding; the pregrasp it held
// before (the shank's middle, upright) put the left wrist into the right's camera housing.
TEST_F(CollisionModelTest, ScissorStabilizePosesClearTheRightWrist) {
  model_.AddTable({0.45, 0.0}, {0.8, 1.2});
  const MotionPlanner planner(&model_);
  const geometry::Pose X_RS(
      Eigen::Matrix3d(Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitZ())),
      Eigen::Vector3d(0.40, 0.06, 0.003));
  auto key_pose = [&](double x, double z, double roll_deg) {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitZ()) *
                              Eigen::AngleAxisd(roll_deg * M_PI / 180.0, Eigen::Vector3d::UnitX())
                                  .toRotationMatrix();
    return X_RS * geometry::Pose(R, Eigen::Vector3d(x, 0.0, z));
  };
  ArmJoints q_left = Home(Arm::kLeft);
  for (const double z : {0.065, 0.034}) {
    const PlanResult plan =
        planner.PlanToPose(Arm::kLeft, q_left, key_pose(-0.06, z, 200.0), kScissorRight, {});
    ASSERT_TRUE(plan.ok()) << "z " << z << ": " << plan.message;
    q_left = plan.waypoints.back();
    for (const char* left : {"left/link5", "left/link6", "left/link7", "left/gripper_base"}) {
      EXPECT_GT(model_.Distance(left, "right/wrist_housing", q_left, kScissorRight), 0.0)
          << left << " at z " << z;
    }
  }
  const PlanResult before = planner.PlanToPose(Arm::kLeft, Home(Arm::kLeft),
                                               key_pose(-0.04, 0.065, 180.0), kScissorRight, {});
  EXPECT_FALSE(before.ok());
}

// ArmsDistance is the smallest left-right distance: it agrees with Distance of the pair it
// names and with every other left-right pair, it is negative exactly where ArmsCollide finds
// an overlap, and neither sees the torso, obstacles or an arm's own links.
TEST_F(CollisionModelTest, ArmsDistanceIsTheClosestLeftRightPairAndSignsContact) {
  CollisionModel model(description_);
  // A box that swallows the right arm's TCP: an obstacle contact, not an arm-arm one.
  const Eigen::Vector3d p_right =
      model.arm_model(Arm::kRight).TcpPose(Home(Arm::kRight)).translation();
  model.SetBox({"crate", geometry::Pose::FromTranslation(p_right), {0.1, 0.1, 0.1}});
  ASSERT_TRUE(model.InCollision(Home(Arm::kLeft), Home(Arm::kRight)));
  EXPECT_FALSE(model.ArmsCollide(Home(Arm::kLeft), Home(Arm::kRight)));
  std::vector<std::string> left, right;
  for (const std::string& name : model.RobotShapeNames()) {
    if (name.rfind("left/", 0) == 0) left.push_back(name);
    if (name.rfind("right/", 0) == 0) right.push_back(name);
  }
  std::mt19937 rng(7);
  const kinematics::ArmModel& left_model = model.arm_model(Arm::kLeft);
  int overlapping = 0, apart = 0;
  for (int i = 0; i < 400; ++i) {
    // The left arm turned towards the right one (joint 1 negative, joint 2 forward), where its
    // forearm meets the right shoulder in about a third of the samples.
    ArmJoints q_left = Home(Arm::kLeft);
    q_left[0] += std::uniform_real_distribution<double>(-1.2, -0.3)(rng);
    q_left[1] += std::uniform_real_distribution<double>(0.8, 1.3)(rng);
    for (int j = 2; j < robot::kArmDof; ++j) {
      q_left[j] += std::uniform_real_distribution<double>(-1.2, 1.2)(rng);
    }
    q_left = left_model.ClampToLimits(q_left);
    const ArmJoints q_right = Home(Arm::kRight);
    CollisionPair closest, hit;
    const double d = model.ArmsDistance(q_left, q_right, &closest);
    const bool collide = model.ArmsCollide(q_left, q_right, &hit);
    // FCL's GJK / EPA agree on the sign to well below a millimetre.
    if (std::abs(d) > 1e-4) {
      ASSERT_EQ(collide, d < 0.0) << "d = " << d << " m, " << closest.a << " / " << closest.b;
    }
    if (collide) {
      ++overlapping;
      EXPECT_EQ(hit.a.rfind("left/", 0), 0u) << hit.a;
      EXPECT_EQ(hit.b.rfind("right/", 0), 0u) << hit.b;
      continue;
    }
    ++apart;
    EXPECT_NEAR(model.Distance(closest.a, closest.b, q_left, q_right), d, 1e-9);
    for (const std::string& a : left) {
      for (const std::string& b : right) {
        // Every left-right pair is checked (none touches at home), so none is closer.
        EXPECT_GE(model.Distance(a, b, q_left, q_right), d - 1e-9) << a << " / " << b;
      }
    }
  }
  EXPECT_GT(overlapping, 20);
  EXPECT_GT(apart, 20);
}

}  // namespace
}  // namespace odil::planning
