// Stage one with the object lying tilted on a support (the 6dof+ condition, docs/stage1.md,
// "Supports"): the ClusterSegmenter splits the object from the block it touches, the
// GlobalRegistration's support sweep recovers the tilt; and the 4-DoF case is unchanged.
// Analytically rendered RGB-D frames (synthetic_scene.h), as in segmenter_test.cc and
// global_registration_test.cc.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <opencv2/core.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "odil/geometry/pose.h"
#include "odil/geometry/so3.h"
#include "odil/perception/global_registration.h"
#include "odil/perception/segmenter.h"
#include "synthetic_scene.h"

namespace odil::perception {
namespace {

using geometry::Pose;
using namespace test;  // NOLINT(build/namespaces): the synthetic scene of synthetic_scene.h.

// The support: a 24 x 24 cm block, 20 cm deep, whose top face passes through `top_W` turned
// by R_tilt (its lower part is hidden under the table, as the simulator's 6dof+ support).
SynthBox Support(const Eigen::Matrix3d& R_tilt, const Eigen::Vector3d& top_W) {
  SynthBox b;
  b.half = Eigen::Vector3d(0.12, 0.12, 0.1);
  b.X_WB = Pose(R_tilt, top_W - R_tilt * Eigen::Vector3d(0.0, 0.0, b.half.z()));
  b.faces.fill(cv::Vec3b(120, 130, 150));  // A grey-blue block with its own texture.
  b.texture = 7;
  return b;
}

Eigen::Matrix3d Tilt(double rx_deg, double ry_deg) {
  return (Eigen::AngleAxisd(ry_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rx_deg * M_PI / 180.0, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// A tilted scene: the support's top centre 6 cm above the table (its lowest top corner stays
// above it up to ~27°), the box on it, turned by `yaw` about the top's normal and slid by
// (dx, dy) in the top's frame.
View TiltedScene(double rx_deg, double ry_deg, double yaw, double dx, double dy,
                 std::uint64_t seed) {
  const Eigen::Matrix3d R = Tilt(rx_deg, ry_deg);
  const Eigen::Vector3d top(0.0, 0.0, 0.06);
  const Pose X_W_top(R, top);
  const SynthBox box = TaskBox(X_W_top * Pose(geometry::RotZ(yaw), Eigen::Vector3d(dx, dy, 0.04)));
  return RenderView({Support(R, top), box}, 1, seed);
}

View DemoScene() {
  return RenderView({TaskBox(Pose(geometry::RotZ(0.3), Eigen::Vector3d(0.0, 0.0, 0.04)))}, 0, 1);
}

// The segmented mask against the rendered one: measured 0.957-0.984 on the tilted scenes here
// (the bottom 4 mm band above the support is left out, as above the table); 0.85 leaves room.
constexpr double kMinIoU = 0.85;
// Unsplit, the box and its block are one cluster that fails the size gate (measured: no
// candidate at all); a mask of it would cover the block too.
constexpr double kMergedMaxIoU = 0.6;

struct TiltCase {
  double rx_deg, ry_deg, yaw, dx, dy;
};
const TiltCase kTiltCases[] = {
    {25.0, 0.0, 0.5, 0.0, 0.0}, {-20.0, 15.0, -0.4, 0.02, -0.01}, {10.0, 22.0, 1.2, -0.01, 0.02}};

TEST(TiltedSupport, SegmenterSplitsTheBoxFromItsSupport) {
  const View demo = DemoScene();
  ClusterSegmenter seg(demo.frame, demo.mask);
  ClusterSegmenterOptions unsplit_options;
  unsplit_options.split_supports = false;
  unsplit_options.split_by_color = false;  // The support's colours differ: that splits it too.
  ClusterSegmenter unsplit(demo.frame, demo.mask, unsplit_options);
  std::uint64_t seed = 20;
  for (const TiltCase& c : kTiltCases) {
    const View live = TiltedScene(c.rx_deg, c.ry_deg, c.yaw, c.dx, c.dy, ++seed);
    const SegmentationResult r = seg.Segment(live.frame);
    ASSERT_TRUE(r.ok()) << r.message << " (tilt " << c.rx_deg << ", " << c.ry_deg << ")";
    const ClusterCandidate& best = r.candidates[static_cast<std::size_t>(r.best_candidate)];
    const double iou = IoU(r.mask, live.mask);
    const double expected_tilt =
        std::acos(Tilt(c.rx_deg, c.ry_deg).col(2).dot(Eigen::Vector3d::UnitZ()));
    std::printf(
        "tilt (%.0f, %.0f): IoU %.3f score %.3f (colour %.2f size %.2f shape %.2f), "
        "support tilt %.1f deg (true %.1f), %d clusters, %zu candidates, %.1f ms\n",
        c.rx_deg, c.ry_deg, iou, r.score, best.color_similarity, best.size_similarity,
        best.shape_similarity, best.support_tilt_rad * 180.0 / M_PI, expected_tilt * 180.0 / M_PI,
        r.num_clusters, r.candidates.size(), r.timings.total_ms);
    EXPECT_GT(iou, kMinIoU);
    EXPECT_GE(best.parent, 0) << "the best candidate should be split from the merged cluster";
    // The plane is fitted on hundreds of points: measured within 0.1°.
    constexpr double kTiltTolerance = 2.0 * M_PI / 180.0;
    EXPECT_NEAR(best.support_tilt_rad, expected_tilt, kTiltTolerance);
    EXPECT_NEAR(r.support_plane_C.head<3>().norm(), 1.0, 1e-9);
    // Without the split the box and its support are one cluster: no good mask.
    const SegmentationResult u = unsplit.Segment(live.frame);
    EXPECT_TRUE(!u.ok() || IoU(u.mask, live.mask) < kMergedMaxIoU)
        << "unsplit: " << ToString(u.status) << " IoU " << IoU(u.mask, live.mask);
  }
}

TEST(TiltedSupport, SegmenterFindsABoxOnALevelBlock) {
  // An object raised on a level block (a shelf, a box): the support plane is parallel to the
  // table, and the size is measured from it.
  const View demo = DemoScene();
  ClusterSegmenter seg(demo.frame, demo.mask);
  const View live = TiltedScene(0.0, 0.0, -0.6, 0.01, 0.0, 31);
  const SegmentationResult r = seg.Segment(live.frame);
  ASSERT_TRUE(r.ok()) << r.message;
  const ClusterCandidate& best = r.candidates[static_cast<std::size_t>(r.best_candidate)];
  EXPECT_GT(IoU(r.mask, live.mask), kMinIoU);
  EXPECT_GE(best.parent, 0);
  EXPECT_LT(best.support_tilt_rad, 2.0 * M_PI / 180.0);
  constexpr double kSizeTolerance = 0.012;  // Quantiles and the 8 mm bottom band.
  EXPECT_NEAR(best.height_m, 0.08, kSizeTolerance);
}

TEST(TiltedSupport, SegmenterKeepsABoxOnTheTableBesideABlock) {
  // 4-DoF: the box on the table, a (tilted) block standing apart. The box's own cluster wins
  // unsplit, and the block's parts do not outscore it.
  const View demo = DemoScene();
  ClusterSegmenter seg(demo.frame, demo.mask);
  const SynthBox box = TaskBox(Pose(geometry::RotZ(-0.2), Eigen::Vector3d(0.12, 0.2, 0.04)));
  const SynthBox block = Support(Tilt(15.0, 0.0), Eigen::Vector3d(-0.1, -0.15, 0.06));
  const View live = RenderView({block, box}, 1, 41);
  const SegmentationResult r = seg.Segment(live.frame);
  ASSERT_TRUE(r.ok()) << r.message;
  const ClusterCandidate& best = r.candidates[static_cast<std::size_t>(r.best_candidate)];
  EXPECT_EQ(best.parent, -1);
  EXPECT_EQ(best.support_tilt_rad, 0.0);
  EXPECT_GT(IoU(r.mask, live.mask), 0.9);  // As segmenter_test.cc's kMinIoU.
}

std::string Dump(const RegistrationResult& r, const View& demo, const View& live) {
  std::ostringstream out;
  out << ToString(r.status) << " " << r.message << ", " << r.support_normals_Cg.size()
      << " support planes\n";
  for (const RegistrationHypothesis& h : r.hypotheses) {
    const ObjectError e = ErrorAtObject(h.dX_CgO, demo, live);
    out << "  " << ToString(h.source) << " k" << h.yaw_step << " fitness " << h.fitness << " ncc "
        << h.color_ncc << " error " << e.translation_m * 1e3 << " mm "
        << e.rotation_rad * 180.0 / M_PI << " deg\n";
  }
  return out.str();
}

// On the 4-DoF scenes of global_registration_test.cc the errors are 0.05-0.85 mm and 0.1-0.3°;
// tilted here, measured 0.13-0.28 mm and 0.11-0.35°. FGR alone also finds these clean views
// (printed as "without the support sweep"), so that is not asserted.
constexpr double kTranslationTolerance = 0.005;
constexpr double kRotationTolerance = 2.0 * M_PI / 180.0;

TEST(TiltedSupport, RegistrationRecoversTheTilt) {
  const View demo = DemoScene();
  const GlobalRegistration reg(demo.frame, demo.mask);
  ClusterSegmenter seg(demo.frame, demo.mask);
  GlobalRegistrationOptions no_sweep_options;
  no_sweep_options.support_yaw_hypotheses = 0;
  const GlobalRegistration no_sweep(demo.frame, demo.mask, no_sweep_options);
  std::uint64_t seed = 50;
  for (const TiltCase& c : kTiltCases) {
    const View live = TiltedScene(c.rx_deg, c.ry_deg, c.yaw, c.dx, c.dy, ++seed);
    const SegmentationResult s = seg.Segment(live.frame);
    ASSERT_TRUE(s.ok()) << s.message;
    const RegistrationResult r = reg.Register(live.frame, s.mask);
    const ObjectError e = ErrorAtObject(r.dX_CgO, demo, live);
    const RegistrationResult a = no_sweep.Register(live.frame, s.mask);
    const ObjectError ea = ErrorAtObject(a.dX_CgO, demo, live);
    std::printf(
        "tilt (%.0f, %.0f) yaw %.1f: %s, error %.2f mm %.2f deg, fitness %.2f ncc %.2f, "
        "%d hypotheses, %.0f ms; without the support sweep: %s, %.1f mm %.1f deg\n",
        c.rx_deg, c.ry_deg, c.yaw, ToString(r.status), e.translation_m * 1e3,
        e.rotation_rad * 180.0 / M_PI, r.fitness, r.color_ncc, r.hypotheses_tried,
        r.timings.total_ms, ToString(a.status), ea.translation_m * 1e3,
        ea.rotation_rad * 180.0 / M_PI);
    ASSERT_TRUE(r.ok()) << Dump(r, demo, live);
    EXPECT_EQ(r.support_normals_Cg.size(), 1u) << Dump(r, demo, live);
    EXPECT_LT(e.translation_m, kTranslationTolerance) << Dump(r, demo, live);
    EXPECT_LT(e.rotation_rad, kRotationTolerance) << Dump(r, demo, live);
  }
}

TEST(TiltedSupport, RegistrationOnTheTableAddsNoSupportHypotheses) {
  // 4-DoF: the ring around the mask is table, so the support sweep stays out (12 hypotheses,
  // as before it existed).
  const View demo = DemoScene();
  const GlobalRegistration reg(demo.frame, demo.mask);
  const View live = RenderView(
      {TaskBox(Pose(geometry::RotZ(0.3 + 0.7), Eigen::Vector3d(0.05, -0.04, 0.04)))}, 0, 61);
  const RegistrationResult r = reg.Register(live.frame, live.mask);
  ASSERT_TRUE(r.ok()) << Dump(r, demo, live);
  EXPECT_TRUE(r.support_normals_Cg.empty());
  EXPECT_EQ(r.hypotheses_tried, 12);
  const ObjectError e = ErrorAtObject(r.dX_CgO, demo, live);
  EXPECT_LT(e.translation_m, kTranslationTolerance);
  EXPECT_LT(e.rotation_rad, kRotationTolerance);
}

TEST(TiltedSupport, OptionsValidateTheSupportFields) {
  ClusterSegmenterOptions s;
  s.support_max_tilt_rad = 2.0;
  EXPECT_THROW(s.Validate(), std::invalid_argument);
  s = ClusterSegmenterOptions();
  s.split_min_size_ratio = 0.5;
  EXPECT_THROW(s.Validate(), std::invalid_argument);
  GlobalRegistrationOptions g;
  g.support_min_tilt_rad = 0.9;  // Above support_max_tilt_rad.
  EXPECT_THROW(g.Validate(), std::invalid_argument);
  g = GlobalRegistrationOptions();
  g.support_yaw_hypotheses = -1;
  EXPECT_THROW(g.Validate(), std::invalid_argument);
}

}  // namespace
}  // namespace odil::perception
