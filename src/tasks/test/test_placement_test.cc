// The 4-DoF test-placement sampler and the true test bottleneck.

#include "odil/tasks/test_placement.h"

#include <gtest/gtest.h>

#include "odil/geometry/so3.h"
#include "odil/sim/world.h"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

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

TEST(TestPlacement, ConditionNames) {
  EXPECT_EQ(ConditionFromString("4dof"), Condition::k4Dof);
  EXPECT_EQ(ConditionFromString("4dof+"), Condition::k4DofPlus);
  EXPECT_EQ(ConditionFromString("6dof+"), Condition::k6DofPlus);
  EXPECT_THROW(ConditionFromString("5dof"), std::invalid_argument);
}

// The + conditions keep the 4dof draw of a seed (same yaw and offset), and add to it.
TEST(TestPlacement, ConditionsShareTheSeedsPlacement) {
  const TaskSpec task = LoadTask("lift_rack");
  for (std::uint64_t seed : {1u, 5u, 9u}) {
    const TestPlacement a = SampleTestPlacement(task, Condition::k4Dof, seed);
    const TestPlacement b = SampleTestPlacement(task, Condition::k4DofPlus, seed);
    const TestPlacement c = SampleTestPlacement(task, Condition::k6DofPlus, seed);
    EXPECT_EQ(a.yaw_rad, b.yaw_rad);
    EXPECT_EQ(a.yaw_rad, c.yaw_rad);
    EXPECT_EQ(a.offset_m, c.offset_m);
    EXPECT_TRUE(a.X_RO.at("rack").isApprox(b.X_RO.at("rack"), 0.0, 0.0));
    EXPECT_TRUE(a.distractors.empty() && a.occluder.empty() && a.support.empty());
    EXPECT_EQ(a.scene.objects.size(), task.scene.objects.size());
  }
}

TEST(TestPlacement, SixDofPlusTiltsUpToThirtyDegreesOnASupport) {
  const TaskSpec task = LoadTask("insert_pencil");
  const Pose X_RO_scene = task.scene.objects[*task.scene.FindObject("sharpener")].X_RO;
  const double max_tilt = 30.0 * M_PI / 180.0;
  double largest = 0.0;
  Eigen::Vector2d extremes = Eigen::Vector2d::Zero();
  for (std::uint64_t seed = 0; seed < 150; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const TestPlacement p = SampleTestPlacement(task, Condition::k6DofPlus, seed);
    const Pose& X_RO = p.X_RO.at("sharpener");
    // The tilt is the angle between the object's z and the vertical (the scene pose is level).
    const double tilt = std::acos(std::clamp(
        (X_RO.rotation() * Eigen::Vector3d::UnitZ()).z(), -1.0, 1.0));
    EXPECT_LE(tilt, max_tilt + 1e-12);
    EXPECT_NEAR(tilt, p.tilt_rad.norm(), 0.06);  // Rx then Ry compose to about the norm.
    largest = std::max(largest, tilt);
    extremes = extremes.cwiseMax(p.tilt_rad.cwiseAbs());
    // The object lies on the support's top face: its origin in the top's plane, same tilt.
    ASSERT_EQ(p.support, "tilt_support");
    const auto support = p.scene.FindObject(p.support);
    ASSERT_TRUE(support.has_value());
    const Pose& X_R_top = p.scene.objects[*support].X_RO;
    EXPECT_NEAR((X_R_top.inverse() * X_RO.translation()).z(), 0.0, 1e-12);
    EXPECT_NEAR((X_R_top.rotation() * Eigen::Vector3d::UnitZ())
                    .dot(X_RO.rotation() * Eigen::Vector3d::UnitZ()), 1.0, 1e-12);
    EXPECT_FALSE(p.scene.objects[*support].object.free);
    // Raised so that nothing dips below the table (z = 0), by no more than the tilt requires.
    EXPECT_GE(X_RO.translation().z(), X_RO_scene.translation().z());
    EXPECT_LT(X_RO.translation().z(), 0.2);
  }
  EXPECT_GT(largest, 0.95 * max_tilt);
  EXPECT_GT(extremes.minCoeff(), 0.9 * max_tilt);  // Both axes are used.
}

// The support's top is centred on the object's footprint, not on its origin: the pan's handle
// reaches 174 mm along its y and its disc 60 mm the other way, so the top's centre is 57 mm
// along the handle, and the top (footprint plus a 2 cm rim) 274 mm long.
TEST(TestPlacement, SixDofPlusSupportIsCentredOnTheFootprint) {
  // The default top (the task file's support_top and support_keep_clear left out).
  TaskSpec task = LoadTask("hang_pan");
  task.randomization.support_top_size_m.setZero();
  task.randomization.support_keep_clear.clear();
  for (std::uint64_t seed = 0; seed < 10; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const TestPlacement p = SampleTestPlacement(task, Condition::k6DofPlus, seed);
    const Pose& X_RO = p.X_RO.at("pan");
    const Pose& X_R_top = p.scene.objects[*p.scene.FindObject(p.support)].X_RO;
    const Eigen::Vector3d center_O = X_RO.inverse() * X_R_top.translation();
    EXPECT_NEAR(center_O.x(), 0.0, 1e-9);
    EXPECT_NEAR(center_O.y(), 0.5 * (0.174 - 0.06), 1e-9);
    EXPECT_NEAR(center_O.z(), 0.0, 1e-9);
  }
}

// hang_pan's own support top (under the disc) and the place where the right arm sets the pan
// down, which the support must leave free.
TEST(TestPlacement, SixDofPlusSupportLeavesTheKeepClearTableFree) {
  const TaskSpec task = LoadTask("hang_pan");
  ASSERT_EQ(task.randomization.support_keep_clear.size(), 1u);
  const RandomizationSpec::KeepClear& clear = task.randomization.support_keep_clear.front();
  int moved = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const TestPlacement p = SampleTestPlacement(task, Condition::k6DofPlus, seed);
    const Pose& X_RO = p.X_RO.at("pan");
    const sim::ObjectInstance& support = p.scene.objects[*p.scene.FindObject(p.support)];
    const Pose& X_R_top = support.X_RO;
    EXPECT_NEAR((X_RO.inverse() * X_R_top.translation()).head<2>().norm(), 0.0, 1e-9);
    // The top's corners on the table, sampled along its edges and inside: none in the disc.
    double closest_m = 1e9;
    for (double u = -1.0; u <= 1.0 + 1e-9; u += 0.05) {
      for (double v = -1.0; v <= 1.0 + 1e-9; v += 0.05) {
        const Eigen::Vector3d q_R =
            X_R_top * Eigen::Vector3d(0.5 * task.randomization.support_top_size_m.x() * u,
                                      0.5 * task.randomization.support_top_size_m.y() * v, 0.0);
        closest_m = std::min(closest_m, (q_R.head<2>() - clear.center_R).norm());
      }
    }
    EXPECT_GE(closest_m, clear.radius_m - 1e-3);
    if (p.note.find("support_keep_clear") != std::string::npos) ++moved;
    // The same seed under 4dof is where it would have been without the rule.
    const TestPlacement four = SampleTestPlacement(task, Condition::k4Dof, seed);
    if (p.note.find("support_keep_clear") == std::string::npos) {
      EXPECT_NEAR((p.offset_m - four.offset_m).norm(), 0.0, 1e-12);
    } else {
      EXPECT_GT((p.offset_m - four.offset_m).norm(), 0.0);
    }
  }
  std::printf("  %d of 20 supports moved to leave the set-down place free\n", moved);
  EXPECT_GT(moved, 0);
}

// Distractors, one of them the task object's shape with another print, on free table spots.
TEST(TestPlacement, FourDofPlusAddsDistractorsAndAnOccluder) {
  for (const char* name : {"lift_rack", "insert_pencil"}) {
    const TaskSpec task = LoadTask(name);
    int with_similar = 0, with_occluder = 0, changed_table = 0;
    for (std::uint64_t seed = 1; seed <= 20; ++seed) {
      SCOPED_TRACE(std::string(name) + " seed " + std::to_string(seed));
      const TestPlacement p = SampleTestPlacement(task, Condition::k4DofPlus, seed);
      EXPECT_GE(p.distractors.size(), 2u) << p.note;
      EXPECT_TRUE(p.support.empty());
      const sim::ObjectInstance& target = p.scene.objects[*p.scene.FindObject(task.task_object)];
      for (const std::string& d : p.distractors) {
        const sim::ObjectInstance& o = p.scene.objects[*p.scene.FindObject(d)];
        EXPECT_FALSE(o.task_object);
        // Off the task object: farther than the objects' sizes allow to touch (the sampler
        // keeps 3 cm between bounding circles; 0.1 m is far below any pair here).
        EXPECT_GT((o.X_RO.translation() - target.X_RO.translation()).head<2>().norm(), 0.1);
        if (o.object.mjcf_fragment == target.object.mjcf_fragment) {
          ++with_similar;
          EXPECT_NE(o.texture_seed_offset, target.texture_seed_offset);
          EXPECT_FALSE(o.recoloured) << "a printed twin differs by its seed alone";
        }
      }
      if (!p.occluder.empty()) {
        ++with_occluder;
        EXPECT_GE(p.occluded_fraction, 0.15);
        EXPECT_LE(p.occluded_fraction, 0.45);
      }
      changed_table += p.scene.table_material.texture.seed != task.scene.table_material.texture.seed;
      // Every light gets a colour draw (world.reality.lighting turns it into a colour); 4dof
      // keeps the scene's lights as they are.
      std::vector<double> draws;
      for (const sim::LightSpec& l : p.scene.lights) {
        EXPECT_GE(l.colour_draw, 0.0);
        EXPECT_LE(l.colour_draw, 1.0);
        draws.push_back(l.colour_draw);
      }
      if (draws.size() >= 2) {
        EXPECT_NE(draws[0], draws[1]);
      }
      for (const sim::LightSpec& l :
           SampleTestPlacement(task, Condition::k4Dof, seed).scene.lights) {
        EXPECT_LT(l.colour_draw, 0.0);
      }
    }
    EXPECT_GE(with_similar, 15) << name;
    EXPECT_GE(with_occluder, 18) << name;
    EXPECT_GE(changed_table, 19) << name;
  }
}

// The twin of a task object drawn in given uniform colours (a user's plain jar) is recoloured,
// since another seed would draw it the same; the placement is otherwise the one a printed
// object gets (no draw is taken for it).
TEST(TestPlacement, TheTwinOfAUniformObjectIsRecoloured) {
  const TaskSpec printed = LoadTask("insert_pencil");
  TaskSpec uniform = printed;
  sim::ObjectInstance& sharpener = uniform.scene.objects[*uniform.scene.FindObject("sharpener")];
  for (sim::MaterialSpec& m : sharpener.object.materials) {
    m.texture.pattern = sim::TexturePattern::kUniform;
    m.texture.base_rgb[0] = 0.16;
    m.texture.base_rgb[1] = 0.32;
    m.texture.base_rgb[2] = 0.78;
  }
  int twins = 0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const TestPlacement a = SampleTestPlacement(printed, Condition::k4DofPlus, seed);
    const TestPlacement b = SampleTestPlacement(uniform, Condition::k4DofPlus, seed);
    ASSERT_EQ(a.distractors, b.distractors);
    for (const std::string& d : b.distractors) {
      const sim::ObjectInstance& o = b.scene.objects[*b.scene.FindObject(d)];
      const sim::ObjectInstance& o_printed = a.scene.objects[*a.scene.FindObject(d)];
      EXPECT_LT((o.X_RO.translation() - o_printed.X_RO.translation()).norm(), 1e-12);
      const bool twin = o.object.mjcf_fragment == sharpener.object.mjcf_fragment;
      twins += twin;
      EXPECT_EQ(o.recoloured, twin) << d;
      EXPECT_FALSE(o_printed.recoloured) << d;
    }
  }
  EXPECT_GE(twins, 4);
}

// In the rendered world the occluder hides part of the task object's global-camera mask (and
// not all of it), the objects rest where the placement put them, and the tilted object stays on
// its support.
TEST(TestPlacement, OccluderOverlapsTheRenderedMaskAndObjectsRest) {
  const TaskSpec task = LoadTask("insert_pencil");
  for (Condition condition : {Condition::k4DofPlus, Condition::k6DofPlus}) {
    for (std::uint64_t seed : {2u, 3u}) {
      SCOPED_TRACE(std::string(ToString(condition)) + " seed " + std::to_string(seed));
      TestPlacement p = SampleTestPlacement(task, condition, seed);
      ASSERT_FALSE(p.occluder.empty()) << p.note;
      sim::WorldOptions options;
      options.seed = seed;
      options.sensor_noise = false;
      Pose X_RO_demo;
      std::unique_ptr<sim::World> world = MakeTestWorld(task, &p, options, &X_RO_demo);
      const Pose X_RO = world->ObjectPose(task.task_object);
      EXPECT_LT((X_RO.translation() - p.X_RO.at(task.task_object).translation()).norm(), 0.004);
      EXPECT_LT(geometry::RotationDistance(X_RO, p.X_RO.at(task.task_object)), 0.03);
      // The reference pose, inferred from the settled test pose, is the demo world's settled
      // pose (what the 4dof path reads directly) up to the difference of two settlings.
      TestPlacement plain = SampleTestPlacement(task, Condition::k4Dof, seed);
      Pose X_RO_demo_settled;
      (void)MakeTestWorld(task, &plain, options, &X_RO_demo_settled);
      const double dt = (X_RO_demo.translation() - X_RO_demo_settled.translation()).norm();
      const double dr = geometry::RotationDistance(X_RO_demo, X_RO_demo_settled);
      std::printf("  %s seed %llu: inferred demo pose vs settled: %.3f mm, %.3f deg\n",
                  ToString(condition), static_cast<unsigned long long>(seed), 1e3 * dt,
                  dr * 180.0 / M_PI);
      EXPECT_LT(dt, 0.001);
      EXPECT_LT(dr, 0.2 * M_PI / 180.0);
      const int global = world->CameraIndex(task.scene.global_camera.name);
      ASSERT_GE(global, 0);
      const int visible = cv::countNonZero(world->CaptureCamera(global, true).task_mask);
      world->SetObjectPose(p.occluder, Pose::FromTranslation(Eigen::Vector3d(0.1, 0.55, 0.0)));
      const int unoccluded = cv::countNonZero(world->CaptureCamera(global, true).task_mask);
      ASSERT_GT(unoccluded, 200);
      const double hidden = 1.0 - static_cast<double>(visible) / unoccluded;
      std::printf("  %s seed %llu: occluder hides %.0f%% of %d pixels (estimated %.0f%%)\n",
                  ToString(condition), static_cast<unsigned long long>(seed), 100 * hidden,
                  unoccluded, 100 * p.occluded_fraction);
      EXPECT_GT(hidden, 0.05);
      EXPECT_LT(hidden, 0.75);
    }
  }
}

// 6dof+ as the experimenter checks it: an object put on the tilted support stays there, 3 s at
// rest after the set-up. Measured before the fixes: the pan crept
// 13-42 mm in 5 s (one contact point between its disc and the box support; now it has feet),
// and uncover_scissor's scissors (friction 0.2) slid up to 152 mm at 30° (now its task file
// allows 10°); the other tasks moved <= 0.1 mm.
TEST(TestPlacement, TiltedObjectsRestOnTheirSupport) {
  for (const std::string& name : BuiltinTaskNames()) {
    const TaskSpec task = LoadTask(name);
    // Two seeds for the two that moved, one for the others (~2.5 s of wall time per world).
    const bool moved_before = name == "hang_pan" || name == "uncover_scissor";
    for (std::uint64_t seed : moved_before ? std::vector<std::uint64_t>{1, 2}
                                           : std::vector<std::uint64_t>{1}) {
      SCOPED_TRACE(name + " seed " + std::to_string(seed));
      TestPlacement p = SampleTestPlacement(task, Condition::k6DofPlus, seed);
      EXPECT_LE(p.tilt_rad.norm(), task.randomization.max_tilt_rad + 1e-12);
      sim::WorldOptions options;
      options.seed = seed;
      options.sensor_noise = false;
      Pose X_RO_demo;
      std::unique_ptr<sim::World> world = MakeTestWorld(task, &p, options, &X_RO_demo);
      const Pose X0 = world->ObjectPose(task.task_object);
      world->Advance(3.0);
      const Pose X1 = world->ObjectPose(task.task_object);
      const double moved_m = (X1.translation() - X0.translation()).norm();
      const double turned_rad = geometry::RotationDistance(X0, X1);
      std::printf("  %s seed %llu: tilt %.1f deg, moved %.2f mm, %.3f deg in 3 s\n", name.c_str(),
                  static_cast<unsigned long long>(seed), p.tilt_rad.norm() * 180.0 / M_PI,
                  1e3 * moved_m, turned_rad * 180.0 / M_PI);
      EXPECT_LT(moved_m, 0.001);
      EXPECT_LT(turned_rad, 0.5 * M_PI / 180.0);
    }
  }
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

