// The success vocabulary measured on placed objects (analytic values), and "held for a time".

#include "odil/tasks/evaluator.h"

#include <gtest/gtest.h>

#include <memory>

#include "odil/geometry/so3.h"

namespace odil::tasks {
namespace {

using geometry::Pose;

// Object poses round-trip through MuJoCo's float64 state and quaternion normalisation.
constexpr double kMeasureTolerance = 1e-9;

class EvaluatorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    task_ = new TaskSpec(LoadTask("insert_pencil"));
    sim::WorldOptions options;
    options.sensor_noise = false;
    world_ = MakeWorld(*task_, options).release();
  }
  static void TearDownTestSuite() {
    delete world_;
    delete task_;
  }
  // Puts the pencil upright (tip down) so that its tip's end, the predicate's point, is at p_SQ
  // in the sharpener's frame.
  static void PlacePencilTip(const Eigen::Vector3d& p_SQ) {
    const Pose X_RS = world_->ObjectPose("sharpener");
    // The tip's end is (0, 0, -0.06) in the pencil's frame.
    const Pose X_SP_upright = Pose::FromTranslation(p_SQ + Eigen::Vector3d(0.0, 0.0, 0.06));
    world_->SetObjectPose("pencil", X_RS * X_SP_upright);
  }
  static TaskSpec* task_;
  static sim::World* world_;
};
TaskSpec* EvaluatorTest::task_ = nullptr;
sim::World* EvaluatorTest::world_ = nullptr;

TEST_F(EvaluatorTest, InsideMeasuresTheDistanceOutsideTheRegion) {
  world_->SetObjectPose("sharpener", Pose::FromTranslation(Eigen::Vector3d(0.42, 0.03, 0.05)));
  const SuccessCondition& inside = task_->success.all[0];
  ASSERT_EQ(inside.kind, ConditionKind::kInside);
  const Eigen::Vector3d hole_centre = 0.5 * (inside.region_min + inside.region_max);

  PlacePencilTip(hole_centre);
  ConditionCheck check = CheckConditions(*world_, task_->success);
  EXPECT_TRUE(check.ok) << check.reason;
  EXPECT_NEAR(check.measurements[0].value, 0.0, kMeasureTolerance);

  // 4 mm beyond the region's +x face.
  PlacePencilTip(Eigen::Vector3d(inside.region_max.x() + 0.004, hole_centre.y(), hole_centre.z()));
  check = CheckConditions(*world_, task_->success);
  EXPECT_FALSE(check.ok);
  EXPECT_NEAR(check.measurements[0].value, 0.004, kMeasureTolerance);
  EXPECT_NE(check.reason.find("inside(pencil, sharpener)"), std::string::npos) << check.reason;

  // Too shallow: 3 mm above the region's top.
  PlacePencilTip(Eigen::Vector3d(hole_centre.x(), hole_centre.y(), inside.region_max.z() + 0.003));
  check = CheckConditions(*world_, task_->success);
  EXPECT_FALSE(check.ok);
  EXPECT_NEAR(check.measurements[0].value, 0.003, kMeasureTolerance);
}

TEST_F(EvaluatorTest, AboveUprightNearApart) {
  const double tilt_rad = 10.0 * M_PI / 180.0;
  const Pose X_RS(geometry::ExpSO3(Eigen::Vector3d(tilt_rad, 0.0, 0.0)),
                  Eigen::Vector3d(0.42, 0.03, 0.07));
  world_->SetObjectPose("sharpener", X_RS);
  world_->SetObjectPose("pencil", Pose::FromTranslation(Eigen::Vector3d(0.42, -0.1, 0.07)));

  SuccessSpec spec;
  SuccessCondition c;
  c.kind = ConditionKind::kAbove;
  c.a = {"sharpener", Eigen::Vector3d::Zero()};
  c.height_m = 0.06;
  spec.all.push_back(c);
  c.kind = ConditionKind::kUpright;
  c.max_tilt_rad = 8.0 * M_PI / 180.0;
  spec.all.push_back(c);
  c.kind = ConditionKind::kNear;
  c.b = {"pencil", Eigen::Vector3d::Zero()};
  c.distance_m = 0.14;
  spec.all.push_back(c);
  c.kind = ConditionKind::kApart;
  spec.all.push_back(c);

  ConditionCheck check = CheckConditions(*world_, spec);
  ASSERT_EQ(check.measurements.size(), 4u);
  EXPECT_NEAR(check.measurements[0].value, 0.07, kMeasureTolerance);
  EXPECT_TRUE(check.measurements[0].ok);
  EXPECT_NEAR(check.measurements[1].value, tilt_rad, kMeasureTolerance);
  EXPECT_FALSE(check.measurements[1].ok);  // 10 deg > 8 deg.
  EXPECT_NEAR(check.measurements[2].value, 0.13, kMeasureTolerance);
  EXPECT_TRUE(check.measurements[2].ok);   // 13 cm <= 14 cm.
  EXPECT_FALSE(check.measurements[3].ok);  // 13 cm < 14 cm.
  EXPECT_FALSE(check.ok);

  // A point fixed in the object: 5 cm along its (tilted) y axis.
  spec.all.resize(1);
  spec.all[0].a.p_OQ = Eigen::Vector3d(0.0, 0.05, 0.0);
  check = CheckConditions(*world_, spec);
  EXPECT_NEAR(check.measurements[0].value, 0.07 + 0.05 * std::sin(tilt_rad), kMeasureTolerance);
}

// relative_to: start (lift_rack): the sharpener starts raised 5 cm and tilted 25 deg, as on a
// 6-DoF+ support; "raised 8 cm and within 8 deg of how it lay" is measured from there.
TEST_F(EvaluatorTest, FromStartMeasuresTheChangeSinceTheTrialBegan) {
  const double tilt_rad = 25.0 * M_PI / 180.0;
  const Pose X_RS_start(geometry::ExpSO3(Eigen::Vector3d(tilt_rad, 0.0, 0.0)),
                        Eigen::Vector3d(0.42, 0.03, 0.05));
  world_->SetObjectPose("sharpener", X_RS_start);
  SuccessSpec spec;
  SuccessCondition c;
  c.kind = ConditionKind::kAbove;
  c.a = {"sharpener", Eigen::Vector3d(0.0, 0.04, 0.0)};  // Off the origin: its rise, not z.
  c.height_m = 0.08;
  c.from_start = true;
  c.label = "above(sharpener)";
  spec.all.push_back(c);
  c.kind = ConditionKind::kUpright;
  c.a.p_OQ = Eigen::Vector3d::Zero();
  c.max_tilt_rad = 8.0 * M_PI / 180.0;
  c.label = "upright(sharpener)";
  spec.all.push_back(c);
  const StartPoses start = RecordStartPoses(*world_, spec);
  ASSERT_EQ(start.count("sharpener"), 1u);
  EXPECT_THROW(CheckConditions(*world_, spec), std::invalid_argument);  // Nothing recorded.

  // Against the world, the start pose is 25 deg from upright; from the start, 0.
  SuccessSpec absolute = spec;
  for (SuccessCondition& a : absolute.all) a.from_start = false;
  EXPECT_NEAR(CheckConditions(*world_, absolute).measurements[1].value, tilt_rad,
              kMeasureTolerance);
  ConditionCheck check = CheckConditions(*world_, spec, &start);
  EXPECT_NEAR(check.measurements[0].value, 0.0, kMeasureTolerance);
  EXPECT_NEAR(check.measurements[1].value, 0.0, kMeasureTolerance);
  EXPECT_FALSE(check.ok);  // Not lifted.

  // Lifted 10 cm straight up, as tilted as it lay: both hold.
  const Eigen::Vector3d up(0.0, 0.0, 0.10);
  world_->SetObjectPose("sharpener", Pose::FromTranslation(up) * X_RS_start);
  check = CheckConditions(*world_, spec, &start);
  EXPECT_NEAR(check.measurements[0].value, 0.10, kMeasureTolerance);
  EXPECT_NEAR(check.measurements[1].value, 0.0, kMeasureTolerance);
  EXPECT_TRUE(check.ok) << check.reason;
  EXPECT_FALSE(CheckConditions(*world_, absolute).ok);  // Against R's z it is still 25 deg off.

  // Lifted 10 cm but turned a further 10 deg about x, the tilt's axis, which is normal to its z
  // axis (one end raised before the other).
  const double turn_rad = 10.0 * M_PI / 180.0;
  const Pose X_RS_turned(geometry::ExpSO3(Eigen::Vector3d(turn_rad, 0.0, 0.0)) *
                             X_RS_start.rotation(),
                         X_RS_start.translation() + up);
  world_->SetObjectPose("sharpener", X_RS_turned);
  check = CheckConditions(*world_, spec, &start);
  EXPECT_NEAR(check.measurements[1].value, turn_rad, kMeasureTolerance);
  EXPECT_FALSE(check.measurements[1].ok);
  EXPECT_NE(check.reason.find("from the start"), std::string::npos) << check.reason;

  // Raised only 5 cm: the rise is short of 8 cm although its z (0.10 + ...) is not.
  world_->SetObjectPose("sharpener",
                        Pose::FromTranslation(Eigen::Vector3d(0.0, 0.0, 0.05)) * X_RS_start);
  check = CheckConditions(*world_, spec, &start);
  EXPECT_NEAR(check.measurements[0].value, 0.05, kMeasureTolerance);
  EXPECT_FALSE(check.measurements[0].ok);
  EXPECT_TRUE(CheckConditions(*world_, absolute).measurements[0].value >= 0.08);
}

TEST_F(EvaluatorTest, HeldForATime) {
  // The sharpener placed 5 cm up without support passes "above 4 cm" now, but falls below it
  // within the first control period of the hold.
  world_->SetObjectPose("sharpener", Pose::FromTranslation(Eigen::Vector3d(0.42, 0.03, 0.05)));
  TaskSpec task = *task_;
  task.success.all = {task_->success.all[1]};
  ASSERT_EQ(task.success.all[0].kind, ConditionKind::kAbove);
  ASSERT_TRUE(CheckConditions(*world_, task.success).ok);
  const Outcome out = Evaluate(*world_, task);
  EXPECT_FALSE(out.success);
  EXPECT_LT(out.held_s, task.success.hold_s);
  EXPECT_NE(out.reason.find("above(sharpener)"), std::string::npos) << out.reason;
}

}  // namespace
// The hold watch (issue 23): quiet while the pencil is in the hand, "dropped" with the object,
// the gripper and the distance once it is away, and silent again for a hand the script opened.
TEST(HoldWatch, NamesTheDroppedObjectAndEndsWhenTheGripperOpens) {
  const TaskSpec task = LoadTask("insert_pencil");
  sim::WorldOptions options;
  options.sensor_noise = false;
  {
    const std::unique_ptr<sim::World> world = MakeWorld(task, options);
    HoldWatch watch(*world, task);
    EXPECT_EQ(watch.Check(*world, "during the servo"), "");
    world->Advance(0.5);  // Held by friction alone: it stays.
    EXPECT_EQ(watch.Check(*world, "during the servo"), "");
    const Pose X_RP = world->ObjectPose("pencil");
    world->SetObjectPose("pencil", Pose::FromTranslation(Eigen::Vector3d(0.0, 0.05, 0.0)) * X_RP);
    const std::string lost = watch.Check(*world, "during the servo");
    EXPECT_EQ(lost.rfind("pencil dropped by the right gripper during the servo (t = ", 0), 0u)
        << lost;
    EXPECT_NE(lost.find(": it is 50 mm from where the gripper held it (holds max_slip 30 mm)"),
              std::string::npos)
        << lost;
    // Kept once lost, even if it is put back.
    world->SetObjectPose("pencil", X_RP);
    EXPECT_EQ(watch.Check(*world, "during the replay"), lost);
  }
  {
    const std::unique_ptr<sim::World> world = MakeWorld(task, options);
    HoldWatch watch(*world, task);
    world->SetGripperTarget(robot::Arm::kRight, 0.03, 15.0);  // The script lets go.
    EXPECT_EQ(watch.Check(*world, "during the replay"), "");
    world->SetObjectPose("pencil", Pose::FromTranslation(Eigen::Vector3d(0.4, 0.2, 0.05)));
    EXPECT_EQ(watch.Check(*world, "during the replay"), "");
  }
  {
    // A set-up grasp that did not hold: lost before the trial starts.
    const std::unique_ptr<sim::World> world = MakeWorld(task, options);
    world->SetObjectPose("pencil", Pose::FromTranslation(Eigen::Vector3d(0.4, 0.2, 0.05)));
    const HoldWatch watch(*world, task);
    EXPECT_NE(watch.lost().find("pencil dropped by the right gripper before the trial started"),
              std::string::npos)
        << watch.lost();
  }
}

}  // namespace odil::tasks
