#include "odil/planning/collision_model.h"

#include <gtest/gtest.h>

#include <random>

#include "odil/kinematics/ik.h"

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

}  // namespace
}  // namespace odil::planning
