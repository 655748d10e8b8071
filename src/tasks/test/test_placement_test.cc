// The 4-DoF test-placement sampler and the true test bottleneck.

#include "odil/tasks/test_placement.h"

#include <gtest/gtest.h>

#include "odil/geometry/so3.h"

namespace odil::tasks {
namespace {

using geometry::Pose;

// Compositions of a few poses: round-off of order 1e-16 per product.
constexpr double kPoseTolerance = 1e-12;

TEST(TestPlacement, FourDofStaysInRangeAndCoversIt) {
  const TaskSpec task = LoadTask("lift_rack");
  const Pose X_RO_scene = task.scene.objects[*task.scene.FindObject("rack")].X_RO;
  const double yaw_range = task.randomization.yaw_range_rad;
  const Eigen::Vector2d offset_range = task.randomization.offset_range_m;
  ASSERT_GT(yaw_range, 0.0);
  double max_yaw = 0.0;
  Eigen::Vector2d max_offset = Eigen::Vector2d::Zero();
  constexpr int kTrials = 500;
  for (std::uint64_t seed = 0; seed < kTrials; ++seed) {
    const TestPlacement p = SampleTestPlacement(task, Condition::k4Dof, seed);
    SCOPED_TRACE("seed " + std::to_string(seed));
    EXPECT_LE(std::abs(p.yaw_rad), yaw_range);
    EXPECT_LE(std::abs(p.offset_m.x()), offset_range.x());
    EXPECT_LE(std::abs(p.offset_m.y()), offset_range.y());
    max_yaw = std::max(max_yaw, std::abs(p.yaw_rad));
    max_offset = max_offset.cwiseMax(p.offset_m.cwiseAbs());
    // The placed pose is the scene pose turned by the yaw about the vertical and shifted.
    const Pose& X_RO = p.X_RO.at("rack");
    const Pose dX_RO = X_RO * X_RO_scene.inverse();
    const Eigen::Vector3d w = geometry::LogSO3(dX_RO.rotation());
    EXPECT_NEAR(w.x(), 0.0, kPoseTolerance);
    EXPECT_NEAR(w.y(), 0.0, kPoseTolerance);
    EXPECT_NEAR(w.z(), p.yaw_rad, kPoseTolerance);
    const Eigen::Vector3d shift = X_RO.translation() - X_RO_scene.translation();
    EXPECT_NEAR(shift.x(), p.offset_m.x(), kPoseTolerance);
    EXPECT_NEAR(shift.y(), p.offset_m.y(), kPoseTolerance);
    EXPECT_NEAR(shift.z(), 0.0, kPoseTolerance);
  }
  // Uniform over the range: 500 draws come within 5% of each bound (a miss has odds ~1e-11).
  EXPECT_GT(max_yaw, 0.95 * yaw_range);
  EXPECT_GT(max_offset.x(), 0.95 * offset_range.x());
  EXPECT_GT(max_offset.y(), 0.95 * offset_range.y());
}

TEST(TestPlacement, IsSeeded) {
  const TaskSpec task = LoadTask("insert_pencil");
  const TestPlacement a = SampleTestPlacement(task, Condition::k4Dof, 7);
  const TestPlacement b = SampleTestPlacement(task, Condition::k4Dof, 7);
  const TestPlacement c = SampleTestPlacement(task, Condition::k4Dof, 8);
  EXPECT_EQ(a.yaw_rad, b.yaw_rad);
  EXPECT_EQ(a.offset_m, b.offset_m);
  EXPECT_TRUE(a.X_RO.at("sharpener").isApprox(b.X_RO.at("sharpener"), 0.0, 0.0));
  EXPECT_NE(a.yaw_rad, c.yaw_rad);
  // Only the randomized objects move (the pencil is in the gripper).
  EXPECT_EQ(a.X_RO.size(), 1u);
  EXPECT_EQ(a.X_RO.count("pencil"), 0u);
}

TEST(TestPlacement, ObjectsMovedTogetherKeepTheirRelativePose) {
  TaskSpec task = LoadTask("insert_pencil");
  task.randomization.objects = {"sharpener", "pencil"};
  const Pose X_RS = task.scene.objects[*task.scene.FindObject("sharpener")].X_RO;
  const Pose X_RP = task.scene.objects[*task.scene.FindObject("pencil")].X_RO;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const TestPlacement p = SampleTestPlacement(task, Condition::k4Dof, seed);
    EXPECT_TRUE((p.X_RO.at("sharpener").inverse() * p.X_RO.at("pencil"))
                    .isApprox(X_RS.inverse() * X_RP, kPoseTolerance, kPoseTolerance))
        << "seed " << seed;
  }
}

TEST(TestPlacement, ConditionsNotYetImplementedAreRefused) {
  const TaskSpec task = LoadTask("lift_rack");
  EXPECT_THROW(SampleTestPlacement(task, Condition::k4DofPlus, 0), std::invalid_argument);
  EXPECT_THROW(SampleTestPlacement(task, Condition::k6DofPlus, 0), std::invalid_argument);
  EXPECT_EQ(ConditionFromString("4dof"), Condition::k4Dof);
  EXPECT_EQ(ConditionFromString("6dof+"), Condition::k6DofPlus);
  EXPECT_THROW(ConditionFromString("5dof"), std::invalid_argument);
}

TEST(TestPlacement, TrueTestBottleneckMovesWithTheObject) {
  const Pose X_RO_demo(geometry::ExpSO3(Eigen::Vector3d(0.0, 0.0, 0.3)),
                       Eigen::Vector3d(0.4, 0.05, 0.0));
  const Pose X_RO_test(geometry::ExpSO3(Eigen::Vector3d(0.0, 0.0, -0.7)),
                       Eigen::Vector3d(0.47, -0.02, 0.0));
  const Pose X_RB(geometry::ExpSO3(Eigen::Vector3d(M_PI, 0.0, 0.0)),
                  Eigen::Vector3d(0.42, 0.0, 0.2));
  const Pose X_RBt = TrueTestBottleneck(X_RO_demo, X_RO_test, X_RB);
  // The bottleneck is fixed in the object: X_OB is the same in demo and test.
  EXPECT_TRUE((X_RO_test.inverse() * X_RBt)
                  .isApprox(X_RO_demo.inverse() * X_RB, kPoseTolerance, kPoseTolerance));
  // No object motion: the demo bottleneck.
  EXPECT_TRUE(TrueTestBottleneck(X_RO_demo, X_RO_demo, X_RB)
                  .isApprox(X_RB, kPoseTolerance, kPoseTolerance));
}

}  // namespace
}  // namespace odil::tasks
