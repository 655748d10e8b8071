#include "odil/coordination/adapt.h"

#include <gtest/gtest.h>

#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "odil/geometry/so3.h"
#include "odil/robot/description.h"

namespace odil::coordination {
namespace {

using geometry::Pose;
using robot::Arm;
using robot::ArmJoints;

// Act IK runs at 1e-7 m / 1e-7 rad (AdaptOptions::ik); adapted EE poses must match the
// transformed demo to 10x that (measured: <= 3.5e-10 m, 1.2e-8 rad).
constexpr double kPoseToleranceM = 1e-6;
constexpr double kPoseToleranceRad = 1e-6;
// Reproduced / replayed joints: the same numbers up to round-off of the seed arithmetic
// (q_prev + (q_demo - q_demo_prev)) and of linear interpolation (~1e-16 per operation).
constexpr double kSameJointsRad = 1e-9;
// Planned key poses are reached by the planner's goal IK (1e-5 m / 1e-4 rad); 10x that.
constexpr double kPlannedPoseToleranceM = 1e-4;
constexpr double kPlannedPoseToleranceRad = 1e-3;
// Output times are k * period; this is round-off of the product.
constexpr double kTimeToleranceS = 1e-9;
// Velocity limits hold to round-off (finite differences of samples; TOTG keeps within 1e-6
// relative, docs/totg.md).
constexpr double kVelocitySlack = 1e-6;
constexpr double kDemoPeriodS = 0.02;
// Straight-line key-pose moves: chords between 5 mm IK steps and TOTG's blends keep the TCP
// this close to the line (measured <= 1.8e-5 m).
constexpr double kLinePathToleranceM = 1e-4;

constexpr Arm kArms[] = {Arm::kLeft, Arm::kRight};

// A smooth joint path: from q0 towards q0 + delta with zero velocity at both ends, plus a
// sinusoid so the EE path curves.
struct JointPath {
  ArmJoints q0 = ArmJoints::Zero();
  ArmJoints delta = ArmJoints::Zero();
  ArmJoints wiggle = ArmJoints::Zero();
  double duration_s = 1.0;
  ArmJoints At(double t_s) const {
    const double u = std::clamp(t_s / duration_s, 0.0, 1.0);
    return q0 + 0.5 * (1.0 - std::cos(M_PI * u)) * delta + std::sin(2.0 * M_PI * u) * wiggle;
  }
};

// The demo: both arms sampled every kDemoPeriodS; the left gripper closes at `close_at_s`.
JointTrajectory MakeDemo(const JointPath& left, const JointPath& right, double duration_s,
                         double close_at_s = 1e9) {
  JointTrajectory demo;
  const int n = static_cast<int>(std::round(duration_s / kDemoPeriodS));
  for (int k = 0; k <= n; ++k) {
    const double t = k * kDemoPeriodS;
    demo.t_s.push_back(t);
    demo.q_rad[0].push_back(left.At(t));
    demo.q_rad[1].push_back(right.At(t));
    demo.gripper_opening_m[0].push_back(t >= close_at_s ? 0.0 : 0.05);
    demo.gripper_force_n[0].push_back(t >= close_at_s ? 15.0 : 5.0);
    demo.gripper_opening_m[1].push_back(0.05);
    demo.gripper_force_n[1].push_back(5.0);
  }
  demo.Validate();
  return demo;
}

// Reference interpolation of the demo (independent of the implementation's).
ArmJoints DemoAt(const JointTrajectory& demo, Arm arm, double t) {
  const auto& q = demo.q_rad[robot::Index(arm)];
  if (t <= 0.0) return q.front();
  if (t >= demo.duration_s()) return q.back();
  size_t k = 0;
  while (demo.t_s[k + 1] < t) ++k;
  const double a = (t - demo.t_s[k]) / (demo.t_s[k + 1] - demo.t_s[k]);
  return (1.0 - a) * q[k] + a * q[k + 1];
}

size_t DemoSampleAtOrBefore(const JointTrajectory& demo, double t) {
  size_t k = 0;
  while (k + 1 < demo.size() && demo.t_s[k + 1] <= t + 1e-9) ++k;
  return k;
}

Primitive Act(double t_begin, double t_end) {
  Primitive p;
  p.kind = PrimitiveKind::kAct;
  p.t_begin_s = t_begin;
  p.t_end_s = t_end;
  return p;
}

KeyPose Key(const Pose& X_RE, KeyPoseFrame frame, bool linear, double opening, double force,
            double dwell = 0.0) {
  KeyPose key;
  key.X_RE = X_RE;
  key.frame = frame;
  key.linear = linear;
  key.gripper_opening_m = opening;
  key.gripper_force_n = force;
  key.dwell_s = dwell;
  return key;
}

// The object moved by 5 cm and turned 20 deg about the vertical through a point between the
// arms' workspaces: dX_RO = T(p + t) Rz(20 deg) T(-p).
Pose KnownObjectMotion() {
  const Eigen::Vector3d p_RP(0.4, 0.0, 0.0);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(20.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return Pose(R, p_RP + Eigen::Vector3d(0.03, 0.04, 0.0) - R * p_RP);
}

class AdaptTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    description_ = std::make_unique<robot::RobotDescription>(robot::DefaultRobotDescription());
    context_ = std::make_unique<AdaptContext>(*description_);
    context_->collision_model().AddTable({0.45, 0.0}, {0.8, 1.2});
  }
  static void TearDownTestSuite() {
    context_.reset();
    description_.reset();
  }

  static const kinematics::ArmModel& Model(Arm arm) { return context_->arm_model(arm); }
  static ArmJoints Home(Arm arm) { return description_->arm(arm).home_rad; }

  // Demo paths near home: every joint moves, none near a limit, arms apart.
  static JointPath LeftPath(double duration_s) {
    JointPath path;
    path.q0 = Home(Arm::kLeft);
    path.delta << 0.25, 0.15, -0.2, -0.2, 0.3, 0.2, -0.3;
    path.wiggle << 0.05, -0.05, 0.05, 0.05, -0.05, 0.05, 0.1;
    path.duration_s = duration_s;
    return path;
  }
  // A demo whose right arm stretches out (shoulder and elbow joints only): its TCP moves 23 cm
  // away from the shoulder by demo t = 2 s.
  static JointTrajectory StretchingDemo() {
    JointPath path = RightPath(2.4);
    path.wiggle = ArmJoints::Zero();
    path.delta = ArmJoints::Zero();
    path.delta[1] = -0.6;
    path.delta[3] = -0.8;
    return MakeDemo(LeftPath(2.4), path, 2.4);
  }
  static JointPath RightPath(double duration_s) {
    JointPath path;
    path.q0 = Home(Arm::kRight);
    path.delta << -0.25, 0.15, 0.2, -0.2, -0.3, 0.2, 0.3;
    path.wiggle << -0.05, -0.05, -0.05, 0.05, 0.05, 0.05, -0.1;
    path.duration_s = duration_s;
    return path;
  }

  // The state when Adapt is called: the servo arm (right) at the test bottleneck, i.e. at
  // dX_RO times its demo pose at t = 0 (solved on the demo's branch); the left arm as in the
  // demo's start.
  static robot::JointState AtTestBottleneck(const JointTrajectory& demo, const Pose& dX_RO) {
    robot::JointState state;
    state.position_rad[0] = demo.q_rad[0].front();
    const ArmJoints q_demo_B = demo.q_rad[1].front();
    const kinematics::IkResult ik = context_->ik(Arm::kRight)
                                        .Solve(dX_RO * Model(Arm::kRight).TcpPose(q_demo_B),
                                               q_demo_B, DefaultTrackingIkOptions());
    EXPECT_TRUE(ik.ok()) << ik.message;
    state.position_rad[1] = ik.q;
    state.gripper_opening_m = {0.05, 0.05};
    return state;
  }

  // --- Invariants every successful result must satisfy ---------------------------------
  static void ExpectWellFormed(const AdaptResult& r, const robot::JointState& current,
                               const AdaptOptions& options) {
    ASSERT_TRUE(r.ok()) << ToString(r.status) << ": " << r.message;
    EXPECT_NO_THROW(r.trajectory.Validate());
    const JointTrajectory& out = r.trajectory;
    ASSERT_GE(out.size(), 2u);
    // One clock at a fixed period: t_k = k T, the last sample exactly at the end.
    for (size_t k = 0; k + 1 < out.size(); ++k) {
      EXPECT_NEAR(out.t_s[k], k * options.sample_period_s, kTimeToleranceS) << k;
    }
    EXPECT_LE(out.t_s.back() - out.t_s[out.size() - 2], options.sample_period_s + 1e-12);
    for (Arm arm : kArms) {
      const int a = robot::Index(arm);
      // Starts exactly where the arm is.
      EXPECT_EQ(out.q_rad[a].front(), current.q(arm)) << robot::ToString(arm);
      const ArmJoints v_max = Model(arm).max_velocity();
      for (size_t k = 1; k < out.size(); ++k) {
        const ArmJoints v = (out.q_rad[a][k] - out.q_rad[a][k - 1]) / (out.t_s[k] - out.t_s[k - 1]);
        ASSERT_TRUE((v.cwiseAbs().array() <= v_max.array() * (1.0 + kVelocitySlack)).all())
            << robot::ToString(arm) << " arm exceeds a velocity limit at t = " << out.t_s[k] << ": "
            << v.transpose();
        ASSERT_TRUE(Model(arm).WithinLimits(out.q_rad[a][k], 1e-9))
            << robot::ToString(arm) << " at t = " << out.t_s[k];
      }
    }
    for (const Phase& phase : r.phases) {
      EXPECT_LE(phase.t_begin_s, phase.t_end_s) << phase.description;
      EXPECT_LE(phase.t_end_s, out.duration_s() + kTimeToleranceS) << phase.description;
    }
  }

  // Adapted act waypoints are IK solutions of dX_RO * X_RE_demo(t) at the demo times.
  static void ExpectActPosesTransformed(const AdaptResult& r, const JointTrajectory& demo,
                                        const Pose& dX_RO, Arm arm) {
    const auto& waypoints = r.act_waypoints[robot::Index(arm)];
    ASSERT_FALSE(waypoints.empty());
    for (const TimedJoints& w : waypoints) {
      const Pose X_RE_expected = dX_RO * Model(arm).TcpPose(DemoAt(demo, arm, w.demo_t_s));
      const Pose X_RE = Model(arm).TcpPose(w.q_rad);
      ASSERT_LT(geometry::TranslationDistance(X_RE, X_RE_expected), kPoseToleranceM)
          << robot::ToString(arm) << " demo t = " << w.demo_t_s;
      ASSERT_LT(geometry::RotationDistance(X_RE, X_RE_expected), kPoseToleranceRad)
          << robot::ToString(arm) << " demo t = " << w.demo_t_s;
    }
  }

  // The output interpolates the act waypoints (joint-space linear between them).
  static void ExpectOutputFollowsWaypoints(const AdaptResult& r, Arm arm) {
    const auto& w = r.act_waypoints[robot::Index(arm)];
    const JointTrajectory& out = r.trajectory;
    int checked = 0;
    for (size_t k = 0; k < out.size(); ++k) {
      const double t = out.t_s[k];
      for (size_t i = 1; i < w.size(); ++i) {
        // Consecutive waypoints of one act (acts of one arm are separate blocks otherwise).
        if (!(w[i - 1].t_s <= t && t <= w[i].t_s) || w[i].demo_t_s <= w[i - 1].demo_t_s) {
          continue;
        }
        const double a = (t - w[i - 1].t_s) / (w[i].t_s - w[i - 1].t_s);
        const ArmJoints q = (1.0 - a) * w[i - 1].q_rad + a * w[i].q_rad;
        ASSERT_LT((out.q_rad[robot::Index(arm)][k] - q).cwiseAbs().maxCoeff(), kSameJointsRad)
            << robot::ToString(arm) << " t = " << t;
        ++checked;
        break;
      }
    }
    EXPECT_GT(checked, 10) << "too few output samples inside the act to mean anything";
  }

  // Both arms' waypoints of a block of overlapping acts lie on one clock: t = c + s t_demo.
  static void ExpectOneClock(const AdaptResult& r, const std::vector<const Phase*>& acts) {
    ASSERT_GE(acts.size(), 2u);
    const double scale = acts.front()->time_scale;
    double offset = std::numeric_limits<double>::quiet_NaN();
    int checked = 0;
    for (const Phase* act : acts) {
      EXPECT_EQ(act->time_scale, scale);
      for (const TimedJoints& w : r.act_waypoints[robot::Index(act->arm)]) {
        if (w.t_s < act->t_begin_s || w.t_s > act->t_end_s) continue;
        const double c = w.t_s - scale * w.demo_t_s;
        if (std::isnan(offset)) offset = c;
        ASSERT_NEAR(c, offset, kTimeToleranceS)
            << robot::ToString(act->arm) << " demo t = " << w.demo_t_s;
        ++checked;
      }
    }
    EXPECT_GT(checked, 20);
  }

  static std::vector<const Phase*> PhasesOf(const AdaptResult& r, PhaseKind kind) {
    std::vector<const Phase*> phases;
    for (const Phase& p : r.phases) {
      if (p.kind == kind) phases.push_back(&p);
    }
    return phases;
  }

  static std::unique_ptr<robot::RobotDescription> description_;
  static std::unique_ptr<AdaptContext> context_;
};

std::unique_ptr<robot::RobotDescription> AdaptTest::description_;
std::unique_ptr<AdaptContext> AdaptTest::context_;

// --- Act-Act ------------------------------------------------------------------------------

TaskPlan ActActPlan() {
  TaskPlan plan;
  plan.paradigm = Paradigm::kActAct;
  plan.servo_arm = Arm::kRight;
  // Overlapping windows: the right (servo) arm acts from the bottleneck, the left joins later.
  plan.primitives[1] = {Act(0.0, 1.6)};
  plan.primitives[0] = {Act(0.4, 2.0)};
  return plan;
}

TEST_F(AdaptTest, ActActIdentityReproducesTheDemo) {
  const JointTrajectory demo = MakeDemo(LeftPath(2.4), RightPath(2.4), 2.4, /*close_at_s=*/1.0);
  const Pose dX_RO = Pose::Identity();
  const robot::JointState current = AtTestBottleneck(demo, dX_RO);
  const AdaptOptions options;
  const AdaptResult r = Adapt(ActActPlan(), demo, dX_RO, current, *context_, options);
  ExpectWellFormed(r, current, options);
  for (Arm arm : kArms) {
    ExpectActPosesTransformed(r, demo, dX_RO, arm);
    ExpectOutputFollowsWaypoints(r, arm);
    // With dX_RO = I the adapted joints are the demo's, not just the EE poses.
    for (const TimedJoints& w : r.act_waypoints[robot::Index(arm)]) {
      ASSERT_LT((w.q_rad - DemoAt(demo, arm, w.demo_t_s)).cwiseAbs().maxCoeff(), kSameJointsRad)
          << robot::ToString(arm) << " demo t = " << w.demo_t_s;
    }
  }
  const auto acts = PhasesOf(r, PhaseKind::kCartesianAct);
  ASSERT_EQ(acts.size(), 2u);
  ExpectOneClock(r, acts);
  // The demo respects the limits, so its timing is kept: the right arm's act lasts 1.6 s.
  for (const Phase* act : acts) {
    EXPECT_EQ(act->time_scale, 1.0);
    EXPECT_NEAR(act->t_end_s - act->t_begin_s, act->demo_t_end_s - act->demo_t_begin_s,
                kTimeToleranceS);
  }
  // Output samples inside the acts are the demo's joints at the mapped demo time, and the left
  // gripper closes when the demo's did.
  const Phase& left_act = *(acts[0]->arm == Arm::kLeft ? acts[0] : acts[1]);
  const double offset = left_act.t_begin_s - left_act.demo_t_begin_s;
  int checked = 0;
  for (size_t k = 0; k < r.trajectory.size(); ++k) {
    const double t = r.trajectory.t_s[k];
    if (t < left_act.t_begin_s || t > left_act.t_end_s) continue;
    const double t_demo = t - offset;
    EXPECT_LT((r.trajectory.q_rad[0][k] - DemoAt(demo, Arm::kLeft, t_demo)).cwiseAbs().maxCoeff(),
              kSameJointsRad);
    const size_t s = DemoSampleAtOrBefore(demo, t_demo);
    EXPECT_EQ(r.trajectory.gripper_opening_m[0][k], demo.gripper_opening_m[0][s]) << t_demo;
    EXPECT_EQ(r.trajectory.gripper_force_n[0][k], demo.gripper_force_n[0][s]) << t_demo;
    ++checked;
  }
  EXPECT_GT(checked, 50);
}

TEST_F(AdaptTest, ActActKnownObjectMotionTransformsTheEePath) {
  const JointTrajectory demo = MakeDemo(LeftPath(2.4), RightPath(2.4), 2.4);
  const Pose dX_RO = KnownObjectMotion();
  const robot::JointState current = AtTestBottleneck(demo, dX_RO);
  const AdaptOptions options;
  const AdaptResult r = Adapt(ActActPlan(), demo, dX_RO, current, *context_, options);
  ExpectWellFormed(r, current, options);
  for (Arm arm : kArms) {
    ExpectActPosesTransformed(r, demo, dX_RO, arm);
    ExpectOutputFollowsWaypoints(r, arm);
  }
  ExpectOneClock(r, PhasesOf(r, PhaseKind::kCartesianAct));
  // The servo arm starts its act where it is (at the test bottleneck): no approach, and its
  // IK keeps the arm's branch (seeded from its joints).
  for (const Phase& phase : r.phases) {
    EXPECT_FALSE(phase.arm == Arm::kRight && phase.kind == PhaseKind::kPlanned)
        << phase.description;
  }
  EXPECT_LT((r.act_waypoints[1].front().q_rad - current.q(Arm::kRight)).cwiseAbs().maxCoeff(),
            1e-3);
}

// --- Stabilize-Act --------------------------------------------------------------------------

// The left arm stabilizes through `keys` over demo [0, 2.4] s while the right (servo) arm acts
// over [0.6, 2.2] s.
TaskPlan StabilizeActPlan(std::vector<KeyPose> keys) {
  TaskPlan plan;
  plan.paradigm = Paradigm::kStabilizeAct;
  plan.servo_arm = Arm::kRight;
  Primitive stabilize;
  stabilize.kind = PrimitiveKind::kStabilize;
  stabilize.t_begin_s = 0.0;
  stabilize.t_end_s = 2.4;
  stabilize.key_poses = std::move(keys);
  plan.primitives[0] = {stabilize};
  plan.primitives[1] = {Act(0.6, 2.2)};
  return plan;
}

TEST_F(AdaptTest, StabilizeActReachesKeyPosesHoldsAndActs) {
  const JointTrajectory demo = MakeDemo(LeftPath(2.4), RightPath(2.4), 2.4);
  for (const Pose& dX_RO : {Pose::Identity(), KnownObjectMotion()}) {
    SCOPED_TRACE(dX_RO.isApprox(Pose::Identity()) ? "dX_RO = I" : "dX_RO known");
    const Arm left = Arm::kLeft;
    const Pose X_RE_pregrasp = Model(left).TcpPose(DemoAt(demo, left, 0.8));
    const Pose X_RE_grasp = Model(left).TcpPose(DemoAt(demo, left, 1.2));
    const TaskPlan plan = StabilizeActPlan(
        {Key(X_RE_pregrasp, KeyPoseFrame::kObject, /*linear=*/false, 0.05, 5.0),
         Key(X_RE_grasp, KeyPoseFrame::kObject, /*linear=*/true, 0.0, 15.0, /*dwell=*/0.2)});
    const robot::JointState current = AtTestBottleneck(demo, dX_RO);
    const AdaptOptions options;
    const AdaptResult r = Adapt(plan, demo, dX_RO, current, *context_, options);
    ExpectWellFormed(r, current, options);
    ExpectActPosesTransformed(r, demo, dX_RO, Arm::kRight);
    ExpectOutputFollowsWaypoints(r, Arm::kRight);

    const auto planned = PhasesOf(r, PhaseKind::kPlanned);
    const auto linear = PhasesOf(r, PhaseKind::kLinear);
    const auto holds = PhasesOf(r, PhaseKind::kHold);
    const auto acts = PhasesOf(r, PhaseKind::kCartesianAct);
    ASSERT_EQ(linear.size(), 1u);
    ASSERT_EQ(holds.size(), 1u);
    ASSERT_EQ(acts.size(), 1u);
    ASSERT_FALSE(planned.empty());
    // Key poses are object-frame: reached at dX_RO X_RE_demo.
    const Pose X_pregrasp = Model(left).TcpPose(planned.front()->q_end_rad);
    EXPECT_EQ(planned.front()->arm, left);
    EXPECT_LT(geometry::TranslationDistance(X_pregrasp, dX_RO * X_RE_pregrasp),
              kPlannedPoseToleranceM);
    EXPECT_LT(geometry::RotationDistance(X_pregrasp, dX_RO * X_RE_pregrasp),
              kPlannedPoseToleranceRad);
    const Pose X_grasp = Model(left).TcpPose(linear.front()->q_end_rad);
    EXPECT_LT(geometry::TranslationDistance(X_grasp, dX_RO * X_RE_grasp), kPoseToleranceM);
    EXPECT_LT(geometry::RotationDistance(X_grasp, dX_RO * X_RE_grasp), kPoseToleranceRad);
    // The straight line: every output sample during it lies on the segment between the two
    // key poses, up to the chords between 5 mm IK steps and TOTG's blends.
    const Eigen::Vector3d a = X_pregrasp.translation(), b = X_grasp.translation();
    for (size_t k = 0; k < r.trajectory.size(); ++k) {
      const double t = r.trajectory.t_s[k];
      if (t < linear.front()->t_begin_s || t > linear.front()->t_end_s) continue;
      const Eigen::Vector3d p = Model(left).TcpPose(r.trajectory.q_rad[0][k]).translation();
      const double u = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
      EXPECT_LT((p - (a + u * (b - a))).norm(), kLinePathToleranceM) << "t = " << t;
    }
    // The stabilize holds still, gripper closed, from reaching the grasp to the end, i.e.
    // through the other arm's whole act, which starts only after the grasp has settled.
    const Phase& hold = *holds.front();
    EXPECT_EQ(hold.arm, left);
    EXPECT_LE(hold.t_begin_s, acts.front()->t_begin_s);
    EXPECT_GE(hold.t_end_s, acts.front()->t_end_s);
    EXPECT_NEAR(hold.t_begin_s - linear.front()->t_end_s, 0.2, kTimeToleranceS);  // The dwell.
    int held = 0;
    for (size_t k = 0; k < r.trajectory.size(); ++k) {
      if (r.trajectory.t_s[k] < hold.t_begin_s) continue;
      ASSERT_EQ(r.trajectory.q_rad[0][k], hold.q_end_rad) << "t = " << r.trajectory.t_s[k];
      EXPECT_EQ(r.trajectory.gripper_opening_m[0][k], 0.0);
      EXPECT_EQ(r.trajectory.gripper_force_n[0][k], 15.0);
      ++held;
    }
    EXPECT_GT(held, 50);
  }
}

// --- Rearrange-Act ---------------------------------------------------------------------------

// A pick (object frame) and place (robot frame, the demonstrated pose) of `arm`, with its key
// poses taken from that arm's demo path at the given times.
Primitive Rearrange(const kinematics::ArmModel& model, const JointTrajectory& demo, Arm arm,
                    double t_begin, double t_end, const std::vector<double>& key_times) {
  Primitive p;
  p.kind = PrimitiveKind::kRearrange;
  p.t_begin_s = t_begin;
  p.t_end_s = t_end;
  p.object = std::string(robot::ToString(arm)) + "_box";
  const KeyPoseFrame frames[] = {KeyPoseFrame::kObject, KeyPoseFrame::kObject, KeyPoseFrame::kRobot,
                                 KeyPoseFrame::kRobot};
  const bool linear[] = {false, true, false, true};
  const double opening[] = {0.05, 0.0, 0.0, 0.05};
  for (size_t k = 0; k < key_times.size(); ++k) {
    p.key_poses.push_back(Key(model.TcpPose(DemoAt(demo, arm, key_times[k])), frames[k], linear[k],
                              opening[k], 10.0, linear[k] ? 0.1 : 0.0));
  }
  return p;
}

void ExpectKeyPosesReached(const AdaptResult& r, const Primitive& p, Arm arm, const Pose& dX_RO,
                           const kinematics::ArmModel& model) {
  size_t k = 0;
  for (const Phase& phase : r.phases) {
    if (phase.arm != arm ||
        (phase.kind != PhaseKind::kPlanned && phase.kind != PhaseKind::kLinear) ||
        phase.primitive_kind != p.kind) {
      continue;
    }
    ASSERT_LT(k, p.key_poses.size());
    const KeyPose& key = p.key_poses[k];
    // Pick poses move with the object; place poses are where the object was in the demo.
    const Pose X_RE_expected = key.frame == KeyPoseFrame::kObject ? dX_RO * key.X_RE : key.X_RE;
    const Pose X_RE = model.TcpPose(phase.q_end_rad);
    const double tol_m = key.linear ? kPoseToleranceM : kPlannedPoseToleranceM;
    const double tol_rad = key.linear ? kPoseToleranceRad : kPlannedPoseToleranceRad;
    EXPECT_LT(geometry::TranslationDistance(X_RE, X_RE_expected), tol_m) << "key pose " << k;
    EXPECT_LT(geometry::RotationDistance(X_RE, X_RE_expected), tol_rad) << "key pose " << k;
    ++k;
  }
  EXPECT_EQ(k, p.key_poses.size());
}

// Replayed waypoints and output samples are the demo's joints, whatever dX_RO is.
void ExpectReplaysDemo(const AdaptResult& r, const JointTrajectory& demo, Arm arm) {
  const auto& waypoints = r.act_waypoints[robot::Index(arm)];
  ASSERT_GT(waypoints.size(), 20u);
  for (const TimedJoints& w : waypoints) {
    ASSERT_LT((w.q_rad - DemoAt(demo, arm, w.demo_t_s)).cwiseAbs().maxCoeff(), kSameJointsRad)
        << robot::ToString(arm) << " demo t = " << w.demo_t_s;
  }
}

TEST_F(AdaptTest, RearrangeActPlacesAsDemonstratedThenReplaysJoints) {
  JointPath left_path = LeftPath(2.0);
  const JointTrajectory demo = MakeDemo(left_path, RightPath(3.6), 3.6);
  for (const Pose& dX_RO : {Pose::Identity(), KnownObjectMotion()}) {
    SCOPED_TRACE(dX_RO.isApprox(Pose::Identity()) ? "dX_RO = I" : "dX_RO known");
    TaskPlan plan;
    plan.paradigm = Paradigm::kRearrangeAct;
    plan.servo_arm = Arm::kRight;
    const Primitive rearrange =
        Rearrange(Model(Arm::kLeft), demo, Arm::kLeft, 0.0, 2.0, {0.5, 0.8, 1.4, 1.7});
    plan.primitives[0] = {rearrange};
    plan.primitives[1] = {Act(2.2, 3.4)};
    const robot::JointState current = AtTestBottleneck(demo, dX_RO);
    const AdaptOptions options;
    const AdaptResult r = Adapt(plan, demo, dX_RO, current, *context_, options);
    ExpectWellFormed(r, current, options);
    ExpectKeyPosesReached(r, rearrange, Arm::kLeft, dX_RO, Model(Arm::kLeft));
    ExpectReplaysDemo(r, demo, Arm::kRight);
    ExpectOutputFollowsWaypoints(r, Arm::kRight);
    const auto replays = PhasesOf(r, PhaseKind::kJointReplay);
    ASSERT_EQ(replays.size(), 1u);
    EXPECT_TRUE(PhasesOf(r, PhaseKind::kCartesianAct).empty());
    // The replay starts after the rearrange and after a planned approach from the bottleneck
    // to the demo's first configuration.
    for (const Phase& phase : r.phases) {
      if (phase.arm == Arm::kLeft) {
        EXPECT_LE(phase.t_end_s, replays.front()->t_begin_s) << phase.description;
      }
    }
    bool approached = false;
    for (const Phase& phase : r.phases) {
      if (phase.arm == Arm::kRight && phase.kind == PhaseKind::kPlanned) {
        approached = true;
        EXPECT_LT((phase.q_end_rad - DemoAt(demo, Arm::kRight, 2.2)).cwiseAbs().maxCoeff(),
                  kSameJointsRad);
      }
    }
    EXPECT_TRUE(approached);
  }
}

// --- Rearrange-Rearrange ---------------------------------------------------------------------

TEST_F(AdaptTest, RearrangeRearrangeSerialisesPlansAndReplaysBothArmsOnOneClock) {
  const JointTrajectory demo = MakeDemo(LeftPath(3.6), RightPath(3.6), 3.6);
  const Pose dX_RO = KnownObjectMotion();
  TaskPlan plan;
  plan.paradigm = Paradigm::kRearrangeRearrange;
  plan.servo_arm = Arm::kRight;
  const Primitive left_rearrange =
      Rearrange(Model(Arm::kLeft), demo, Arm::kLeft, 0.0, 1.5, {0.3, 0.6, 1.2});
  // Overlaps the left rearrange in the demo.
  const Primitive right_rearrange =
      Rearrange(Model(Arm::kRight), demo, Arm::kRight, 0.5, 2.0, {0.8, 1.1, 1.7});
  plan.primitives[0] = {left_rearrange, Act(2.2, 3.2)};
  plan.primitives[1] = {right_rearrange, Act(2.4, 3.4)};
  const robot::JointState current = AtTestBottleneck(demo, dX_RO);
  const AdaptOptions options;
  const AdaptResult r = Adapt(plan, demo, dX_RO, current, *context_, options);
  ExpectWellFormed(r, current, options);
  ExpectKeyPosesReached(r, left_rearrange, Arm::kLeft, dX_RO, Model(Arm::kLeft));
  ExpectKeyPosesReached(r, right_rearrange, Arm::kRight, dX_RO, Model(Arm::kRight));
  for (Arm arm : kArms) {
    ExpectReplaysDemo(r, demo, arm);
    ExpectOutputFollowsWaypoints(r, arm);
  }
  const auto replays = PhasesOf(r, PhaseKind::kJointReplay);
  ASSERT_EQ(replays.size(), 2u);
  ExpectOneClock(r, replays);
  // Planned motions of the two arms never overlap in time: the planner treats the other arm
  // as a static obstacle. The left rearrange (earlier in the demo) runs first.
  for (const Phase& a : r.phases) {
    if (a.arm != Arm::kLeft || a.primitive_kind != PrimitiveKind::kRearrange) continue;
    for (const Phase& b : r.phases) {
      if (b.arm != Arm::kRight || b.primitive_kind != PrimitiveKind::kRearrange) continue;
      EXPECT_LE(a.t_end_s, b.t_begin_s) << a.description << " / " << b.description;
    }
  }
}

// --- Timing ----------------------------------------------------------------------------------

TEST_F(AdaptTest, TooFastActIsSlowedDownNotClipped) {
  // j1 of the right arm moves 1 rad in 0.4 s with a (1 - cos) profile: peak 3.93 rad/s, 1.25x
  // its limit (pi rad/s).
  JointPath fast = RightPath(0.4);
  fast.delta = ArmJoints::Zero();
  fast.delta[0] = -1.0;
  fast.wiggle = ArmJoints::Zero();
  const JointTrajectory demo = MakeDemo(LeftPath(0.6), fast, 0.6);
  TaskPlan plan;
  plan.paradigm = Paradigm::kActAct;
  plan.primitives[1] = {Act(0.0, 0.6)};
  const Pose dX_RO = Pose::Identity();
  const robot::JointState current = AtTestBottleneck(demo, dX_RO);
  const AdaptOptions options;
  const AdaptResult r = Adapt(plan, demo, dX_RO, current, *context_, options);
  ExpectWellFormed(r, current, options);  // Includes: every sample within the velocity limits.
  const auto acts = PhasesOf(r, PhaseKind::kCartesianAct);
  ASSERT_EQ(acts.size(), 1u);
  const double scale = acts.front()->time_scale;
  EXPECT_GT(scale, 1.1);
  EXPECT_NEAR(acts.front()->t_end_s - acts.front()->t_begin_s, scale * 0.6, kTimeToleranceS);
  // Slowed down just enough: the fastest waypoint step is exactly at the limit; and the path
  // is the demo's (time scaled, not clipped).
  const auto& w = r.act_waypoints[1];
  const ArmJoints v_max = Model(Arm::kRight).max_velocity();
  double peak = 0.0;
  for (size_t i = 1; i < w.size(); ++i) {
    peak = std::max(peak, ((w[i].q_rad - w[i - 1].q_rad).cwiseAbs().array() /
                           (v_max.array() * (w[i].t_s - w[i - 1].t_s)))
                              .maxCoeff());
  }
  EXPECT_NEAR(peak, 1.0, 1e-9);
  ExpectReplaysDemo(r, demo, Arm::kRight);
}

// --- Failures --------------------------------------------------------------------------------

TEST_F(AdaptTest, UnreachablePoseIsIkFailedWithItsTime) {
  const JointTrajectory demo = MakeDemo(LeftPath(2.4), RightPath(2.4), 2.4);
  TaskPlan plan;
  plan.paradigm = Paradigm::kActAct;
  plan.primitives[1] = {Act(0.4, 1.6)};
  // 1.5 m up: further from the shoulder than the arm can reach (a proof, no iteration).
  const Pose dX_RO = Pose::FromTranslation(Eigen::Vector3d(0.0, 0.0, 1.5));
  const robot::JointState current = AtTestBottleneck(demo, Pose::Identity());
  const AdaptResult r = Adapt(plan, demo, dX_RO, current, *context_);
  EXPECT_EQ(r.status, AdaptStatus::kIkFailed) << r.message;
  EXPECT_NEAR(r.failed_demo_time_s, 0.4, kTimeToleranceS);
  EXPECT_EQ(r.failed_arm, Arm::kRight);
  const Pose X_RE_expected = dX_RO * Model(Arm::kRight).TcpPose(DemoAt(demo, Arm::kRight, 0.4));
  EXPECT_TRUE(r.failed_X_RE.isApprox(X_RE_expected, 1e-12, 1e-12));
  EXPECT_NE(r.message.find("0.4"), std::string::npos) << r.message;
  EXPECT_TRUE(r.trajectory.t_s.empty());
  EXPECT_TRUE(r.phases.empty());
}

// --- The arms keep clear of each other ------------------------------------------------------

// A demo whose left arm swings its elbow towards the right arm's upper arm while the right
// (servo) arm holds still at home; the TCP path is left free to move the elbow about (about
// half of the distance's gradient lies in the arm's self-motion). Found by sampling
// configurations near home with the collision model: at the end of kNearDelta left/link4 is
// 8.5 mm from right/link2 (between the padded shapes; 18.5 mm between the links);
// kThroughDelta puts it 6.5 mm into the link (16.5 mm into the padded shape); kGrazeDelta
// leaves the links 2.1 mm apart (7.9 mm into the padded shapes).
const ArmJoints kNearDelta =
    (ArmJoints() << 1.460, -0.858, -1.122, 0.036, -0.596, 0.589, -0.392).finished();
const ArmJoints kThroughDelta =
    (ArmJoints() << 1.495, -1.176, -0.761, 0.506, -0.275, 0.751, 0.467).finished();
const ArmJoints kGrazeDelta =
    (ArmJoints() << 1.466, -1.126, -0.790, 0.504, 0.106, 1.178, 0.047).finished();

class ArmsApartTest : public AdaptTest {
 protected:
  static JointTrajectory TowardsTheRightArm(const ArmJoints& delta) {
    JointPath left;
    left.q0 = Home(Arm::kLeft);
    left.delta = delta;
    left.duration_s = 2.0;  // There at the end of the left act (ActActPlan: 0.4-2.0 s).
    JointPath right;
    right.q0 = Home(Arm::kRight);
    right.duration_s = 2.4;
    return MakeDemo(left, right, 2.4);
  }
  // Padded left-right distance of the left act's waypoints against the right arm, which
  // holds still in these demos (any of its waypoints is where it is).
  static double ClosestApproach(const AdaptResult& r) {
    double closest = std::numeric_limits<double>::infinity();
    const ArmJoints& q_right = r.act_waypoints[1].front().q_rad;
    for (const TimedJoints& w : r.act_waypoints[1]) {
      EXPECT_EQ(w.q_rad, q_right) << "the right arm was to hold still";
    }
    for (const TimedJoints& w : r.act_waypoints[0]) {
      closest = std::min(closest, context_->collision_model().ArmsDistance(w.q_rad, q_right));
    }
    return closest;
  }
  static double DemoClosestApproach(const JointTrajectory& demo) {
    double closest = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < demo.size(); ++k) {
      closest = std::min(
          closest, context_->collision_model().ArmsDistance(demo.q_rad[0][k], demo.q_rad[1][k]));
    }
    return closest;
  }
};

// The left arm's elbow comes 8.5 mm from the right arm in the demo. Adapted (dX_RO = I), its
// EE path is the demo's to IK precision, but its elbow swings out along the self-motion: the
// closest approach is the clearance (measured: 0.0200 m). Without the avoidance the demo's joints
// come back.
TEST_F(ArmsApartTest, ActKeepsClearOfTheOtherArmAlongItsSelfMotion) {
  const JointTrajectory demo = TowardsTheRightArm(kNearDelta);
  const double demo_closest_m = DemoClosestApproach(demo);
  ASSERT_GT(demo_closest_m, 0.0);
  ASSERT_LT(demo_closest_m, 0.01);
  const robot::JointState current = AtTestBottleneck(demo, Pose::Identity());
  AdaptOptions options;
  const AdaptResult r = Adapt(ActActPlan(), demo, Pose::Identity(), current, *context_, options);
  ExpectWellFormed(r, current, options);
  for (Arm arm : kArms) {
    ExpectActPosesTransformed(r, demo, Pose::Identity(), arm);
    ExpectOutputFollowsWaypoints(r, arm);
  }
  const double closest_m = ClosestApproach(r);
  std::printf("closest approach: demo %.4f m, adapted %.4f m (clearance %.3f m)\n", demo_closest_m,
              closest_m, options.arm_clearance_m);
  EXPECT_GT(closest_m, options.arm_clearance_m - 1e-3);

  options.arm_clearance_m = 0.0;
  const AdaptResult plain =
      Adapt(ActActPlan(), demo, Pose::Identity(), current, *context_, options);
  ASSERT_TRUE(plain.ok()) << plain.message;
  for (const TimedJoints& w : plain.act_waypoints[0]) {
    ASSERT_LT((w.q_rad - DemoAt(demo, Arm::kLeft, w.demo_t_s)).cwiseAbs().maxCoeff(),
              kSameJointsRad);
  }
  EXPECT_NEAR(ClosestApproach(plain), demo_closest_m, 1e-3);
}

// A demo whose left elbow passes 6.5 mm into the right upper arm: without the avoidance the
// adaptation refuses it before anything moves, naming the two links and when; unchecked it is
// returned as before (the arms would meet); with the avoidance the elbow goes around
// (measured: 0.0200 m clear).
TEST_F(ArmsApartTest, ArmsThatWouldMeetFailBeforeAnythingMoves) {
  const JointTrajectory demo = TowardsTheRightArm(kThroughDelta);
  const double padding_m = context_->collision_model().padding_m();
  ASSERT_LT(DemoClosestApproach(demo) + 2.0 * padding_m, -0.005);
  const robot::JointState current = AtTestBottleneck(demo, Pose::Identity());
  AdaptOptions options;
  options.arm_clearance_m = 0.0;
  const AdaptResult r = Adapt(ActActPlan(), demo, Pose::Identity(), current, *context_, options);
  ASSERT_EQ(r.status, AdaptStatus::kArmCollision) << ToString(r.status) << ": " << r.message;
  EXPECT_EQ(r.failed_arm, Arm::kLeft);  // The arm that adapted around the servo arm.
  EXPECT_GT(r.failed_demo_time_s, 0.4);
  EXPECT_LE(r.failed_demo_time_s, 2.0);
  EXPECT_NE(r.message.find("left/link"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("right/link2"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("no avoidance"), std::string::npos) << r.message;
  // Refused where the links first come within 2 mm: "... 1.15 mm apart" (measured).
  EXPECT_TRUE(r.message.find(" mm apart") != std::string::npos ||
              r.message.find("overlapping by") != std::string::npos)
      << r.message;
  std::printf("%s\n", r.message.c_str());
  EXPECT_TRUE(r.trajectory.t_s.empty());
  EXPECT_TRUE(r.phases.empty());
  // The left arm's TCP there (failed_X_RE) is the demo's at that time.
  EXPECT_LT(
      geometry::TranslationDistance(
          r.failed_X_RE, Model(Arm::kLeft).TcpPose(DemoAt(demo, Arm::kLeft, r.failed_demo_time_s))),
      1e-6);

  options.check_arm_collisions = false;
  EXPECT_TRUE(Adapt(ActActPlan(), demo, Pose::Identity(), current, *context_, options).ok());

  // Links 2.1 mm apart touch only the padding, a margin for planning: not a collision.
  options.check_arm_collisions = true;
  const JointTrajectory grazing = TowardsTheRightArm(kGrazeDelta);
  ASSERT_LT(DemoClosestApproach(grazing), 0.0);
  ASSERT_GT(DemoClosestApproach(grazing) + 2.0 * padding_m, 0.002);
  const AdaptResult grazed = Adapt(ActActPlan(), grazing, Pose::Identity(),
                                   AtTestBottleneck(grazing, Pose::Identity()), *context_, options);
  EXPECT_TRUE(grazed.ok()) << grazed.message;

  const AdaptOptions defaults;
  const AdaptResult around = Adapt(ActActPlan(), demo, Pose::Identity(), current, *context_);
  ExpectWellFormed(around, current, defaults);
  ExpectActPosesTransformed(around, demo, Pose::Identity(), Arm::kLeft);
  std::printf("closest approach, the elbow around: %.4f m\n", ClosestApproach(around));
  EXPECT_GT(ClosestApproach(around), defaults.arm_clearance_m - 1e-3);
}

// A stabilize whose straight line to its second key pose brings the left gripper into the
// right one, standing at home (the grippers' orientations as at home, the left TCP from 20 cm
// to 6 cm beside the right's, where the pads overlap by 16 mm): refused before anything moves,
// naming the line and the pair. The first key pose is planned, so the line is not replanned.
TEST_F(ArmsApartTest, StraightLineIntoTheOtherArmIsRefused) {
  const JointTrajectory demo = TowardsTheRightArm(ArmJoints::Zero());
  const Arm left = Arm::kLeft;
  const Pose X_RE_home = Model(left).TcpPose(Home(left));
  const Eigen::Vector3d p_right = Model(Arm::kRight).TcpPose(Home(Arm::kRight)).translation();
  auto beside_right = [&](double dy_m) {
    return Pose(X_RE_home.rotation(), p_right + Eigen::Vector3d(0.0, dy_m, 0.0));
  };
  const TaskPlan plan =
      StabilizeActPlan({Key(beside_right(0.20), KeyPoseFrame::kRobot, /*linear=*/false, 0.05, 5.0),
                        Key(beside_right(0.06), KeyPoseFrame::kRobot, /*linear=*/true, 0.05, 5.0)});
  const robot::JointState current = AtTestBottleneck(demo, Pose::Identity());
  AdaptOptions options;
  const AdaptResult r = Adapt(plan, demo, Pose::Identity(), current, *context_, options);
  ASSERT_EQ(r.status, AdaptStatus::kArmCollision) << ToString(r.status) << ": " << r.message;
  std::printf("%s\n", r.message.c_str());
  EXPECT_EQ(r.failed_arm, left);
  EXPECT_NE(r.message.find("key pose 1"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("straight line"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("left/"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("right/"), std::string::npos) << r.message;
  // Where it stopped is on the line, short of its end.
  const double y = r.failed_X_RE.translation().y() - p_right.y();
  EXPECT_GT(y, 0.06);
  EXPECT_LT(y, 0.20);
  EXPECT_TRUE(r.trajectory.t_s.empty());

  options.check_arm_collisions = false;
  EXPECT_TRUE(Adapt(plan, demo, Pose::Identity(), current, *context_, options).ok());
}

// The servo arm reaches the bottleneck with another elbow angle than the demo's (the servo's
// own redundancy resolution): the act keeps the EE on the adapted path from the first
// waypoint on, while the redundancy pull brings the elbow back to the demo's choice. Without
// the pull the offset stays.
TEST_F(AdaptTest, RedundancyPullBringsTheElbowBackToTheDemos) {
  const JointTrajectory demo = MakeDemo(LeftPath(2.4), RightPath(2.4), 2.4);
  const Pose dX_RO = Pose::Identity();
  const kinematics::ArmModel& model = Model(Arm::kRight);
  const ArmJoints q_demo_B = demo.q_rad[1].front();
  // The self-motion direction at the bottleneck: the Jacobian's null space (7 joints, 6-DoF).
  const Eigen::JacobiSVD<kinematics::ArmJacobian> svd(model.Jacobian(q_demo_B),
                                                      Eigen::ComputeFullV);
  const ArmJoints null_direction = svd.matrixV().col(robot::kArmDof - 1);
  const kinematics::IkResult other_elbow = context_->ik(Arm::kRight).Solve(
      model.TcpPose(q_demo_B), q_demo_B + 0.3 * null_direction, DefaultTrackingIkOptions());
  ASSERT_TRUE(other_elbow.ok()) << other_elbow.message;
  const double offset_start = (other_elbow.q - q_demo_B).cwiseAbs().maxCoeff();
  ASSERT_GT(offset_start, 0.1) << "the start should be on another elbow angle";
  robot::JointState current = AtTestBottleneck(demo, dX_RO);
  current.position_rad[1] = other_elbow.q;

  auto final_offset = [&](const AdaptOptions& options) {
    const AdaptResult r = Adapt(ActActPlan(), demo, dX_RO, current, *context_, options);
    ExpectWellFormed(r, current, options);
    ExpectActPosesTransformed(r, demo, dX_RO, Arm::kRight);
    const auto& w = r.act_waypoints[1];
    EXPECT_EQ(w.front().q_rad, other_elbow.q) << "the act starts on the arm's own branch";
    return (w.back().q_rad - DemoAt(demo, Arm::kRight, w.back().demo_t_s)).cwiseAbs().maxCoeff();
  };
  const AdaptOptions with_pull;
  AdaptOptions without_pull;
  without_pull.redundancy_pull = 0.0;
  const double pulled = final_offset(with_pull);
  const double kept = final_offset(without_pull);
  std::printf("elbow offset from the demo: %.3f rad at the start, %.2e with the pull, %.3f "
              "without, at the act's end\n",
              offset_start, pulled, kept);
  EXPECT_LT(pulled, 1e-3);
  EXPECT_GT(kept, 0.05);
}

// The right arm's TCP moves 23 cm away from its shoulder; dX_RO pushes the path outwards so
// that its end lies 1 cm beyond the arm's reach. As the arm stretches out, the IK branch the
// adaptation follows ends: the next waypoint's solution needs a joint step far larger than
// the demo's, which is refused (not executed) with the demo time; past the bound the path
// becomes unreachable anyway (ik_failed at or before the first provably unreachable pose).
TEST_F(AdaptTest, PathLeavingTheWorkspaceIsRefusedWhereItsBranchEnds) {
  const kinematics::ArmModel& model = Model(Arm::kRight);
  const JointTrajectory demo = StretchingDemo();
  const Eigen::Vector3d p_RE_end = model.TcpPose(DemoAt(demo, Arm::kRight, 2.0)).translation();
  const Eigen::Vector3d u = (p_RE_end - model.shoulder_R()).normalized();
  const double beyond_reach_m = 0.01;
  const Pose dX_RO = Pose::FromTranslation(
      (model.reach_bound_m() - (p_RE_end - model.shoulder_R()).norm() + beyond_reach_m) * u);
  // The first demo time whose adapted pose is provably out of reach.
  double t_proof = -1.0;
  for (double t : demo.t_s) {
    const Eigen::Vector3d p = (dX_RO * model.TcpPose(DemoAt(demo, Arm::kRight, t))).translation();
    if (t >= 0.4 && (p - model.shoulder_R()).norm() > model.reach_bound_m()) {
      t_proof = t;
      break;
    }
  }
  ASSERT_GT(t_proof, 0.4);
  TaskPlan plan;
  plan.paradigm = Paradigm::kActAct;
  plan.primitives[1] = {Act(0.4, 2.0)};
  const robot::JointState current = AtTestBottleneck(demo, Pose::Identity());

  // The branch test alone (no subdivision of a long step).
  AdaptOptions undivided;
  undivided.max_step_subdivision = 1;
  const AdaptResult r = Adapt(plan, demo, dX_RO, current, *context_, undivided);
  EXPECT_EQ(r.status, AdaptStatus::kBranchJump) << r.message;
  EXPECT_GT(r.failed_demo_time_s, 0.4) << "the window's start is reachable";
  EXPECT_LT(r.failed_demo_time_s, t_proof);
  EXPECT_EQ(r.failed_arm, Arm::kRight);
  const Pose X_RE_expected = dX_RO * model.TcpPose(DemoAt(demo, Arm::kRight, r.failed_demo_time_s));
  EXPECT_TRUE(r.failed_X_RE.isApprox(X_RE_expected, 1e-12, 1e-12));
  EXPECT_NE(r.message.find("branch jump"), std::string::npos) << r.message;
  EXPECT_TRUE(r.trajectory.t_s.empty());

  // Without the branch test the adaptation jumps on and then fails on an unreachable pose.
  AdaptOptions no_branch_test = undivided;
  no_branch_test.branch_step_ratio = 1e6;
  const AdaptResult jumped = Adapt(plan, demo, dX_RO, current, *context_, no_branch_test);
  EXPECT_EQ(jumped.status, AdaptStatus::kIkFailed) << jumped.message;
  EXPECT_GT(jumped.failed_demo_time_s, r.failed_demo_time_s);
  EXPECT_LE(jumped.failed_demo_time_s, t_proof);

  // With the default subdivision the step that jumped is divided: where the arm's stretch is
  // continuous it is followed further on the same branch (in parts, each under the bound),
  // and the path is refused at or before the first provably unreachable pose all the same.
  const AdaptResult divided = Adapt(plan, demo, dX_RO, current, *context_);
  EXPECT_TRUE(divided.status == AdaptStatus::kBranchJump ||
              divided.status == AdaptStatus::kIkFailed)
      << divided.message;
  EXPECT_GE(divided.failed_demo_time_s, r.failed_demo_time_s);
  EXPECT_LE(divided.failed_demo_time_s, t_proof);
  const Pose X_RE_divided =
      dX_RO * model.TcpPose(DemoAt(demo, Arm::kRight, divided.failed_demo_time_s));
  EXPECT_TRUE(divided.failed_X_RE.isApprox(X_RE_divided, 1e-12, 1e-12));
  EXPECT_TRUE(divided.trajectory.t_s.empty());
  std::printf("branch jump refused at demo t = %.2f s; divided: %s at %.2f s; proof %.2f s\n",
              r.failed_demo_time_s, ToString(divided.status), divided.failed_demo_time_s,
              t_proof);
}

// Just past the edge of the workspace (the path's end a fraction of a millimetre beyond what
// the arm reaches), the exact IK stalls short of its 1e-7 tolerance; its best configuration is
// accepted within the continuation tolerances (0.5 mm / 0.5 deg) instead of refusing the whole
// act (lift_rack under a 56 deg yaw, joint 2 at its limit). The edge is found by bisection with
// the acceptance disabled (a tolerance of 1 um); 0.2 mm past it the default adapts, every
// waypoint within 0.5 mm of the transformed demo, and the strict setting refuses.
TEST_F(AdaptTest, PathEndingJustPastTheWorkspaceEdgeIsFollowedWithinTheTolerance) {
  const kinematics::ArmModel& model = Model(Arm::kRight);
  const JointTrajectory demo = StretchingDemo();
  const Eigen::Vector3d p_RE_end = model.TcpPose(DemoAt(demo, Arm::kRight, 2.0)).translation();
  const Eigen::Vector3d u = (p_RE_end - model.shoulder_R()).normalized();
  TaskPlan plan;
  plan.paradigm = Paradigm::kActAct;
  plan.primitives[1] = {Act(0.4, 2.0)};
  const robot::JointState current = AtTestBottleneck(demo, Pose::Identity());
  AdaptOptions strict;
  strict.continuation_tolerance_m = 1e-6;
  strict.continuation_tolerance_rad = 1e-6;
  auto shifted = [&](double shift_m) { return Pose::FromTranslation(shift_m * u); };
  // Bisection on the outward shift: [reachable, not reachable] under the strict setting.
  double lo = 0.0, hi = 0.2;
  ASSERT_TRUE(Adapt(plan, demo, shifted(lo), current, *context_, strict).ok());
  ASSERT_FALSE(Adapt(plan, demo, shifted(hi), current, *context_, strict).ok());
  while (hi - lo > 2e-5) {
    const double mid = 0.5 * (lo + hi);
    (Adapt(plan, demo, shifted(mid), current, *context_, strict).ok() ? lo : hi) = mid;
  }
  const double shift_m = hi + 2e-4;
  EXPECT_FALSE(Adapt(plan, demo, shifted(shift_m), current, *context_, strict).ok());
  const AdaptResult r = Adapt(plan, demo, shifted(shift_m), current, *context_);
  ExpectWellFormed(r, current, AdaptOptions());
  double worst_m = 0.0;
  for (const TimedJoints& w : r.act_waypoints[1]) {
    const Pose X_RE_expected = shifted(shift_m) * model.TcpPose(DemoAt(demo, Arm::kRight, w.demo_t_s));
    const Pose X_RE = model.TcpPose(w.q_rad);
    worst_m = std::max(worst_m, geometry::TranslationDistance(X_RE, X_RE_expected));
    EXPECT_LE(geometry::RotationDistance(X_RE, X_RE_expected), AdaptOptions().continuation_tolerance_rad);
  }
  EXPECT_LE(worst_m, AdaptOptions().continuation_tolerance_m);
  EXPECT_GT(worst_m, 1e-5) << "the end is past the edge: not reached exactly";
  std::printf("edge of the workspace %.2f mm out; 0.2 mm past it the worst waypoint is %.3f mm "
              "off\n", 1e3 * hi, 1e3 * worst_m);
}

// An act whose first adapted poses are out of reach (the demo's approach from far away, swung
// out by dX_RO) starts at its first reachable pose, within max_unreachable_approach_s; the
// planned approach goes there. The demo here retracts the stretched right arm, and dX_RO
// shifts the path outwards so that its start is provably beyond the reach bound.
TEST_F(AdaptTest, ActWhoseStartIsOutOfReachStartsAtItsFirstReachablePose) {
  const kinematics::ArmModel& model = Model(Arm::kRight);
  JointPath retract = RightPath(2.4);
  retract.wiggle = ArmJoints::Zero();
  ArmJoints stretch = ArmJoints::Zero();
  stretch[1] = -0.6;
  stretch[3] = -0.8;
  retract.q0 = RightPath(2.4).q0 + stretch;
  retract.delta = -stretch;
  const JointTrajectory demo = MakeDemo(LeftPath(2.4), retract, 2.4);
  const Eigen::Vector3d p_RE_start = model.TcpPose(DemoAt(demo, Arm::kRight, 0.4)).translation();
  const Eigen::Vector3d u = (p_RE_start - model.shoulder_R()).normalized();
  const Pose dX_RO = Pose::FromTranslation(
      (model.reach_bound_m() - (p_RE_start - model.shoulder_R()).norm() + 0.01) * u);
  ASSERT_GT((dX_RO * p_RE_start - model.shoulder_R()).norm(), model.reach_bound_m());
  TaskPlan plan;
  plan.paradigm = Paradigm::kActAct;
  plan.primitives[1] = {Act(0.4, 2.0)};
  const robot::JointState current = AtTestBottleneck(demo, Pose::Identity());

  AdaptOptions no_skip;
  no_skip.max_unreachable_approach_s = 0.0;
  const AdaptResult refused = Adapt(plan, demo, dX_RO, current, *context_, no_skip);
  EXPECT_EQ(refused.status, AdaptStatus::kIkFailed) << refused.message;
  EXPECT_NEAR(refused.failed_demo_time_s, 0.4, kTimeToleranceS);

  const AdaptResult r = Adapt(plan, demo, dX_RO, current, *context_);
  ExpectWellFormed(r, current, AdaptOptions());
  ExpectActPosesTransformed(r, demo, dX_RO, Arm::kRight);
  const double t_first = r.act_waypoints[1].front().demo_t_s;
  EXPECT_GT(t_first, 0.4);
  EXPECT_LE(t_first, 0.4 + AdaptOptions().max_unreachable_approach_s);
  // Every skipped pose is out of reach of the solver (it starts at the first one it solves).
  EXPECT_EQ(r.act_waypoints[1].back().demo_t_s, 2.0);
  std::printf("act starts at demo t = %.2f s (window from 0.4 s)\n", t_first);
}

// A stabilize that starts while the other arm acts (in the demo) runs before those acts: the
// planner needs the other arm still, and the act needs the object stabilized.
TEST_F(AdaptTest, StabilizeStartingDuringAnActRunsBeforeIt) {
  const JointTrajectory demo = MakeDemo(LeftPath(2.4), RightPath(2.4), 2.4);
  TaskPlan plan;
  plan.paradigm = Paradigm::kStabilizeAct;
  Primitive stabilize;
  stabilize.kind = PrimitiveKind::kStabilize;
  stabilize.t_begin_s = 0.8;
  stabilize.t_end_s = 2.4;
  stabilize.key_poses = {Key(Model(Arm::kLeft).TcpPose(DemoAt(demo, Arm::kLeft, 1.2)),
                             KeyPoseFrame::kObject, /*linear=*/false, 0.0, 15.0)};
  plan.primitives[0] = {stabilize};
  plan.primitives[1] = {Act(0.0, 2.0)};
  const Pose dX_RO = KnownObjectMotion();
  const robot::JointState current = AtTestBottleneck(demo, dX_RO);
  const AdaptOptions options;
  const AdaptResult r = Adapt(plan, demo, dX_RO, current, *context_, options);
  ExpectWellFormed(r, current, options);
  const auto acts = PhasesOf(r, PhaseKind::kCartesianAct);
  const auto holds = PhasesOf(r, PhaseKind::kHold);
  ASSERT_EQ(acts.size(), 1u);
  ASSERT_EQ(holds.size(), 1u);
  EXPECT_LE(holds.front()->t_begin_s, acts.front()->t_begin_s);
  EXPECT_GE(holds.front()->t_end_s, acts.front()->t_end_s);
  const auto planned = PhasesOf(r, PhaseKind::kPlanned);
  ASSERT_FALSE(planned.empty());
  EXPECT_NE(planned.front()->description.find("run before"), std::string::npos)
      << planned.front()->description;
}

TEST_F(AdaptTest, KeyPoseInsideTheTableIsPlanningFailed) {
  const JointTrajectory demo = MakeDemo(LeftPath(2.4), RightPath(2.4), 2.4);
  TaskPlan plan;
  plan.paradigm = Paradigm::kStabilizeAct;
  Primitive stabilize;
  stabilize.kind = PrimitiveKind::kStabilize;
  stabilize.t_begin_s = 0.5;
  stabilize.t_end_s = 2.4;
  Pose X_RE = Model(Arm::kLeft).TcpPose(DemoAt(demo, Arm::kLeft, 1.2));
  X_RE = Pose(X_RE.rotation(), Eigen::Vector3d(X_RE.translation().x(), X_RE.translation().y(),
                                               -0.05));  // 5 cm below the table top.
  stabilize.key_poses = {Key(X_RE, KeyPoseFrame::kRobot, /*linear=*/false, 0.0, 15.0)};
  plan.primitives[0] = {stabilize};
  plan.primitives[1] = {Act(0.0, 2.0)};
  const robot::JointState current = AtTestBottleneck(demo, Pose::Identity());
  const AdaptResult r = Adapt(plan, demo, Pose::Identity(), current, *context_);
  EXPECT_EQ(r.status, AdaptStatus::kPlanningFailed) << r.message;
  EXPECT_EQ(r.failed_arm, Arm::kLeft);
  EXPECT_EQ(r.failed_demo_time_s, 0.5);
  EXPECT_TRUE(r.failed_X_RE.isApprox(X_RE, 1e-12, 1e-12));
  EXPECT_TRUE(r.trajectory.t_s.empty());
}

TEST_F(AdaptTest, BadInputIsAStatus) {
  const JointTrajectory demo = MakeDemo(LeftPath(2.4), RightPath(2.4), 2.4);
  const robot::JointState current = AtTestBottleneck(demo, Pose::Identity());
  {
    TaskPlan plan = ActActPlan();
    plan.primitives[0] = {Act(0.4, 3.0)};  // After the demo's end.
    const AdaptResult r = Adapt(plan, demo, Pose::Identity(), current, *context_);
    EXPECT_EQ(r.status, AdaptStatus::kInvalidInput);
    EXPECT_NE(r.message.find("after the demo's end"), std::string::npos) << r.message;
  }
  {
    TaskPlan plan = ActActPlan();
    plan.primitives[0].front().kind = PrimitiveKind::kStabilize;  // Not in Act-Act.
    const AdaptResult r = Adapt(plan, demo, Pose::Identity(), current, *context_);
    EXPECT_EQ(r.status, AdaptStatus::kInvalidInput) << r.message;
  }
  {
    const Pose nan_pose =
        Pose::FromTranslation(Eigen::Vector3d(std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0));
    const AdaptResult r = Adapt(ActActPlan(), demo, nan_pose, current, *context_);
    EXPECT_EQ(r.status, AdaptStatus::kInvalidInput);
  }
  {
    robot::JointState outside = current;
    outside.position_rad[0][3] = Model(Arm::kLeft).upper_limits()[3] + 0.1;
    const AdaptResult r = Adapt(ActActPlan(), demo, Pose::Identity(), outside, *context_);
    EXPECT_EQ(r.status, AdaptStatus::kJointLimit);
    EXPECT_EQ(r.failed_arm, Arm::kLeft);
  }
  {
    AdaptOptions options;
    options.sample_period_s = 0.0;
    const AdaptResult r = Adapt(ActActPlan(), demo, Pose::Identity(), current, *context_, options);
    EXPECT_EQ(r.status, AdaptStatus::kInvalidInput);
    EXPECT_NE(r.message.find("sample_period_s"), std::string::npos) << r.message;
  }
}

}  // namespace
}  // namespace odil::coordination
