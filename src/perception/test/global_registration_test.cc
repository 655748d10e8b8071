// GlobalRegistration (PPCR of the task object, Stage One) on analytically rendered RGB-D frames
// (synthetic_scene.h) with known motion, and Eq. (2) on known frames.

#include "odil/perception/global_registration.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "odil/camera/intrinsics.h"
#include "odil/geometry/pose.h"
#include "odil/geometry/so3.h"
#include "synthetic_scene.h"

namespace odil::perception {
namespace {

using geometry::Pose;
using namespace test;  // NOLINT(build/namespaces): the synthetic scene of synthetic_scene.h.

// Almost straight down from 0.8 m: only the box's top face is seen, a rectangle that fits itself
// turned by 180° as well as unturned.
Pose TopView() { return LookAt(Eigen::Vector3d(0.02, 0.0, 0.8), Eigen::Vector3d::Zero()); }

// The task box alone (index 0) from X_WC.
View RenderBox(const SynthBox& box, std::uint64_t seed, const Pose& X_WC = ObliqueView()) {
  return RenderView({box}, 0, seed, X_WC);
}

// The hypotheses, for failure messages.
std::string Dump(const RegistrationResult& r, const Pose& truth) {
  std::ostringstream out;
  out << ToString(r.status) << " " << r.message << " best " << r.best_hypothesis << " rival "
      << r.rival_hypothesis << "\n";
  for (const RegistrationHypothesis& h : r.hypotheses) {
    out << "  " << ToString(h.source) << " k" << h.yaw_step << " fitness " << h.fitness << " rmse "
        << h.inlier_rmse_m << " ncc " << h.color_ncc << " rotation error "
        << geometry::RotationDistance(h.dX_CgO, truth) * 180.0 / M_PI << " deg\n";
  }
  return out.str();
}

// Measured on these scenes (0.5 mm white depth noise, oblique view): 0.05-0.85 mm and
// 0.1-0.3° at the object; tolerances ~6x above.
constexpr double kTranslationTolerance = 0.005;
constexpr double kRotationTolerance = 2.0 * M_PI / 180.0;

class GlobalRegistrationTest : public ::testing::Test {
 protected:
  void SetUp() override { demo_ = RenderBox(TaskBox(0.0, 0.0, 0.3), 1); }
  View demo_;
};

TEST_F(GlobalRegistrationTest, RecoversKnownMotions) {
  const GlobalRegistration reg(demo_.frame, demo_.mask);
  struct Motion {
    double dx, dy, dyaw;
  };
  const Motion motions[] = {{0.05, -0.03, 40.0}, {-0.08, 0.06, -60.0}, {0.12, 0.0, 10.0}};
  std::uint64_t seed = 10;
  for (const Motion& m : motions) {
    const View live = RenderBox(TaskBox(m.dx, m.dy, 0.3 + m.dyaw * M_PI / 180.0), ++seed);
    const RegistrationResult r = reg.Register(live.frame, live.mask);
    ASSERT_TRUE(r.ok()) << ToString(r.status) << ": " << r.message << " (seed " << seed << ")";
    const ObjectError e = ErrorAtObject(r.dX_CgO, demo_, live);
    std::printf("motion dyaw %.0f: error at the object %.2f mm %.2f deg\n", m.dyaw,
                e.translation_m * 1e3, e.rotation_rad * 180.0 / M_PI);
    EXPECT_LT(e.translation_m, kTranslationTolerance) << "motion dyaw " << m.dyaw;
    // The true δ maps the demo cloud onto the live one: dX_CgO ≈ X_CO_live X_CO_demo⁻¹.
    const Pose truth = live.X_CO * demo_.X_CO.inverse();
    EXPECT_LT(e.rotation_rad, kRotationTolerance) << "motion dyaw " << m.dyaw << Dump(r, truth);
    EXPECT_LT(geometry::RotationDistance(r.dX_CgO, truth), kRotationTolerance);
    EXPECT_GT(r.fitness, 0.5);
    EXPECT_EQ(r.hypotheses_tried, 12);  // (FGR, RANSAC) x 2 yaw turns + 8 sweep steps.
    EXPECT_GT(r.timings.total_ms, 0.0);
  }
}

TEST(GlobalRegistration, ColourBreaksTheTieOfASymmetricView) {
  // Seen from above, the box's top face fits itself turned by 180° as well as unturned: the
  // geometry ties, only the texture tells them apart.
  const View demo = RenderBox(TaskBox(0.0, 0.0, 0.3), 1, TopView());
  const View live = RenderBox(TaskBox(0.03, -0.02, 0.3 + M_PI), 2, TopView());
  const Pose truth = live.X_CO * demo.X_CO.inverse();

  // A single face leaves the in-plane pose to its edges (point-to-plane has no grip on a plane
  // sliding in itself): measured 4-5 mm and 1-2.7°, so ~3x and ~2x above.
  constexpr double kTopViewTranslationTolerance = 0.015;
  constexpr double kTopViewRotationTolerance = 5.0 * M_PI / 180.0;

  // Default options: the coloured ICP pulls the hypotheses into the right pose or leaves them
  // scoring below it.
  const RegistrationResult r =
      GlobalRegistration(demo.frame, demo.mask).Register(live.frame, live.mask);
  ASSERT_TRUE(r.ok()) << Dump(r, truth);
  ObjectError e = ErrorAtObject(r.dX_CgO, demo, live);
  EXPECT_LT(e.translation_m, kTopViewTranslationTolerance) << Dump(r, truth);
  EXPECT_LT(e.rotation_rad, kTopViewRotationTolerance) << Dump(r, truth);
  std::printf("top view, default: error at the object %.2f mm %.2f deg\n", e.translation_m * 1e3,
              e.rotation_rad * 180.0 / M_PI);

  // Geometry-only ICP, every hypothesis refined: the half-turn survives as a rival with the
  // same fitness, and colour agreement decides (measured NCC ~0.75 against ~-0.3).
  GlobalRegistrationOptions geometric;
  geometric.colored_icp = false;
  geometric.max_refined_hypotheses = 100;
  geometric.refine_score_window = 10.0;
  const RegistrationResult g =
      GlobalRegistration(demo.frame, demo.mask, geometric).Register(live.frame, live.mask);
  ASSERT_TRUE(g.ok()) << Dump(g, truth);
  e = ErrorAtObject(g.dX_CgO, demo, live);
  EXPECT_LT(e.translation_m, kTopViewTranslationTolerance) << Dump(g, truth);
  EXPECT_LT(e.rotation_rad, kTopViewRotationTolerance) << Dump(g, truth);
  ASSERT_GE(g.rival_hypothesis, 0) << Dump(g, truth);
  // The half-turn: the refined hypothesis with the best fitness among those more than 90° off
  // the truth (other wrong hypotheses, e.g. RANSAC's, may score higher as the reported rival
  // but do not tie on fitness).
  int half_turn = -1;
  for (std::size_t i = 0; i < g.hypotheses.size(); ++i) {
    if (geometry::RotationDistance(g.hypotheses[i].dX_CgO, truth) <= M_PI / 2) continue;
    if (half_turn < 0 ||
        g.hypotheses[i].fitness > g.hypotheses[static_cast<std::size_t>(half_turn)].fitness) {
      half_turn = static_cast<int>(i);
    }
  }
  ASSERT_GE(half_turn, 0) << "no refined hypothesis is more than 90 deg off: " << Dump(g, truth);
  const RegistrationHypothesis& rival = g.hypotheses[static_cast<std::size_t>(half_turn)];
  constexpr double kFitnessTie = 0.05;  // Measured gap ~0.01.
  EXPECT_GT(rival.fitness, g.fitness - kFitnessTie) << Dump(g, truth);
  constexpr double kMinNccGap = 0.5;
  EXPECT_LT(rival.color_ncc, g.color_ncc - kMinNccGap) << Dump(g, truth);
  std::printf(
      "top view, geometric ICP: error at the object %.2f mm %.2f deg; fitness %.3f vs "
      "rival %.3f, NCC %.2f vs rival %.2f\n",
      e.translation_m * 1e3, e.rotation_rad * 180.0 / M_PI, g.fitness, rival.fitness, g.color_ncc,
      rival.color_ncc);
}

TEST_F(GlobalRegistrationTest, UpAxisIsTheTableNormal) {
  const GlobalRegistration reg(demo_.frame, demo_.mask);
  const Pose X_CW = BaseScene().X_WC.inverse();
  const Eigen::Vector3d up_C = X_CW.rotation_matrix().col(2);
  constexpr double kNormalTolerance = 0.01;  // rad; the plane fit on ~8k points.
  EXPECT_LT(std::acos(std::min(1.0, reg.up_Cg().dot(up_C))), kNormalTolerance);
}

TEST_F(GlobalRegistrationTest, RefusesAWrongObject) {
  const GlobalRegistration reg(demo_.frame, demo_.mask);
  // A long thin bar where the box should be: the box cannot be fitted onto it.
  SynthBox bar = TaskBox(0.0, 0.05, 1.0);
  bar.half = Eigen::Vector3d(0.15, 0.015, 0.015);
  bar.X_WB = Pose(geometry::RotZ(1.0), Eigen::Vector3d(0.0, 0.05, bar.half.z()));
  const View live = RenderBox(bar, 31);
  const RegistrationResult r = reg.Register(live.frame, live.mask);
  std::printf("box registered onto a bar: %s, fitness %.3f, RMSE %.2f mm\n", ToString(r.status),
              r.fitness, r.inlier_rmse_m * 1e3);
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(r.status == RegistrationStatus::kLowFitness ||
              r.status == RegistrationStatus::kHighRmse ||
              r.status == RegistrationStatus::kColorMismatch)
      << ToString(r.status) << ": " << r.message;
}

TEST_F(GlobalRegistrationTest, RefusesTheSameShapeWithAnotherTexture) {
  // Geometry fits, texture does not: only the colour gate can tell.
  const GlobalRegistration reg(demo_.frame, demo_.mask);
  EXPECT_TRUE(reg.demo_textured());
  SynthBox other = TaskBox(0.05, 0.02, 0.3 + 0.4);
  other.texture = 77;  // Another print: other cells, and the face colours swapped around.
  std::rotate(other.faces.begin(), other.faces.begin() + 2, other.faces.end());
  const View live = RenderBox(other, 35);
  const RegistrationResult r = reg.Register(live.frame, live.mask);
  std::printf("box registered onto a box of another print: %s, fitness %.3f, NCC %.2f\n",
              ToString(r.status), r.fitness, r.color_ncc);
  EXPECT_EQ(r.status, RegistrationStatus::kColorMismatch) << r.message;
  EXPECT_GT(r.fitness, reg.options().min_fitness);  // The geometric gates alone would accept it.
}

TEST_F(GlobalRegistrationTest, CandidatesAreRankedByThePrintMoreThanByTheOverlap) {
  // The task box, partly hidden (its live mask cut: an occluder), and a look-alike of the same
  // shape and face colours with another cell print, fully in view: both pass the gates. The
  // look-alike overlaps the demo cloud more; candidate_color_weight lets the print decide.
  SynthBox task = TaskBox(0.1, 0.06, 0.3 + 0.2);
  SynthBox look_alike = TaskBox(-0.12, -0.08, 0.3 - 0.1);
  look_alike.texture = 5;
  const std::vector<SynthBox> boxes = {task, look_alike};
  const View live = RenderView(boxes, 0, 41);
  const View other = RenderView(boxes, 1, 41);
  cv::Mat hidden = live.mask.clone();  // The right 40 % of the task box hidden.
  const cv::Rect box = cv::boundingRect(hidden);
  const int cut = box.x + box.width * 6 / 10;
  hidden(cv::Rect(cut, box.y, box.x + box.width - cut, box.height)).setTo(0);
  const GlobalRegistration reg(demo_.frame, demo_.mask);
  const RegistrationResult r_task = reg.Register(live.frame, hidden);
  const RegistrationResult r_other = reg.Register(live.frame, other.mask);
  std::printf("partly hidden task box: %s fitness %.3f NCC %.3f; look-alike: %s fitness %.3f "
              "NCC %.3f\n",
              ToString(r_task.status), r_task.fitness, r_task.color_ncc, ToString(r_other.status),
              r_other.fitness, r_other.color_ncc);
  ASSERT_TRUE(r_task.ok()) << r_task.message;
  ASSERT_TRUE(r_other.ok()) << "the look-alike must pass the gates for this test: " << r_other.message;
  // The situation of the trial scenes: the look-alike overlaps more, the task object's print
  // lines up better, by enough that the hypotheses' weight would pick the look-alike.
  ASSERT_GT(r_other.fitness - r_task.fitness,
            reg.options().color_weight * (r_task.color_ncc - r_other.color_ncc));

  SegmentationResult segmentation;
  segmentation.status = SegmentationStatus::kOk;
  segmentation.mask = other.mask;  // The segmenter's best: the look-alike.
  SegmentationAlternative alternative;
  alternative.candidate = 1;
  alternative.mask = hidden;
  segmentation.alternatives.push_back(alternative);
  int chosen = -2;
  const RegistrationResult r = RegisterCandidates(reg, live.frame, segmentation, &chosen);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(chosen, 0);  // alternatives[0]: the task box.
  const ObjectError e = ErrorAtObject(r.dX_CgO, demo_, live);
  EXPECT_LT(e.translation_m, kTranslationTolerance);
  EXPECT_LT(e.rotation_rad, kRotationTolerance);

  // Control: ranked like the hypotheses (weight 0.5), the look-alike wins.
  GlobalRegistrationOptions hypotheses_weight;
  hypotheses_weight.candidate_color_weight = hypotheses_weight.color_weight;
  const GlobalRegistration old_rule(demo_.frame, demo_.mask, hypotheses_weight);
  EXPECT_TRUE(RegisterCandidates(old_rule, live.frame, segmentation, &chosen).ok());
  EXPECT_EQ(chosen, -1);
}

// The task box half hidden behind a tall box standing between it and the camera: few of the
// demo points find a live point of the mask, so fitness falls below min_fitness in the right
// pose. Compared with the whole live depth image, the demo points in view agree with it (the
// hidden ones are behind the occluder and not counted), and the occlusion-aware gate accepts
// the right pose; with fitness alone it is refused.
TEST_F(GlobalRegistrationTest, OcclusionAwareFitnessAcceptsAHalfHiddenObject) {
  const SynthBox task = TaskBox(0.0, 0.0, 0.3 + 0.3);
  const Eigen::Vector3d eye = ObliqueView().translation();
  // On the line of sight, 40 % of the way to the camera, shifted sideways to hide about half.
  const Eigen::Vector3d towards = 0.4 * Eigen::Vector3d(eye.x(), eye.y(), 0.0);
  SynthBox occluder = TaskBox(towards.x(), towards.y() + 0.015, 0.0);
  occluder.half = Eigen::Vector3d(0.02, 0.04, 0.12);
  occluder.X_WB = Pose(Eigen::Matrix3d::Identity(),
                       Eigen::Vector3d(towards.x(), towards.y() + 0.015, occluder.half.z()));
  occluder.texture = 9;
  const View live = RenderView({task, occluder}, 0, 43);
  const View unhidden = RenderBox(task, 43);
  const double shown = static_cast<double>(cv::countNonZero(live.mask)) /
                       static_cast<double>(cv::countNonZero(unhidden.mask));
  const GlobalRegistration reg(demo_.frame, demo_.mask);
  const RegistrationResult r = reg.Register(live.frame, live.mask);
  GlobalRegistrationOptions fitness_alone;
  fitness_alone.occlusion_aware_fitness = false;
  const GlobalRegistration plain(demo_.frame, demo_.mask, fitness_alone);
  const RegistrationResult r_plain = plain.Register(live.frame, live.mask);
  std::printf("box %.0f %% in view: fitness %.3f, depth agreement %.3f of %.3f compared: %s; "
              "fitness alone: %s\n",
              100.0 * shown, r.fitness, r.depth_agreement, r.visible_fraction, ToString(r.status),
              ToString(r_plain.status));
  ASSERT_LT(shown, 0.6) << "the occluder must hide a large part for this test";
  ASSERT_LT(r.fitness, reg.options().min_fitness) << "fitness alone must refuse for this test";
  EXPECT_EQ(r_plain.status, RegistrationStatus::kLowFitness) << r_plain.message;
  ASSERT_TRUE(r.ok()) << r.message << "\n" << Dump(r, Pose());
  EXPECT_GE(r.depth_agreement, reg.options().min_depth_agreement);
  const ObjectError e = ErrorAtObject(r.dX_CgO, demo_, live);
  EXPECT_LT(e.translation_m, kTranslationTolerance);
  EXPECT_LT(e.rotation_rad, kRotationTolerance);
}

TEST_F(GlobalRegistrationTest, SweepsSlideAlongAMaskHoldingATouchingObject) {
  // The task box and a box of the same shape with other colours and print, touching it end to
  // end, segmented as one cluster (split_blocks' joined pair). The sweeps (FGR off; at
  // least one feature method must stay on) from the mask's centre put the demo box between the
  // two and ICP slides onto either; from the slid pivots one start sits on the task box.
  const SynthBox task = TaskBox(0.02, -0.03, 0.3 + 0.4);
  SynthBox neighbour = task;
  neighbour.X_WB = task.X_WB * Pose::FromTranslation(Eigen::Vector3d(2.0 * task.half.x() + 0.001, 0, 0));
  neighbour.texture = 5;
  for (cv::Vec3b& face : neighbour.faces) face = cv::Vec3b(face[2], face[0], face[1]);
  const std::vector<SynthBox> boxes = {task, neighbour};
  const View live = RenderView(boxes, 0, 43);
  const cv::Mat both = live.mask | RenderView(boxes, 1, 43).mask;
  GlobalRegistrationOptions sweeps_only;
  sweeps_only.use_fgr = false;
  const GlobalRegistration reg(demo_.frame, demo_.mask, sweeps_only);
  const RegistrationResult r = reg.Register(live.frame, both);
  const ObjectError e = ErrorAtObject(r.dX_CgO, demo_, live);
  std::printf("slid sweeps: %s fitness %.3f NCC %.3f, error %.2f mm %.2f deg\n", ToString(r.status),
              r.fitness, r.color_ncc, 1e3 * e.translation_m, e.rotation_rad * 180 / M_PI);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_LT(e.translation_m, kTranslationTolerance) << Dump(r, live.X_CO * demo_.X_CO.inverse());
  EXPECT_LT(e.rotation_rad, kRotationTolerance);

  // Control: from the centre only, no start lands on the task box.
  GlobalRegistrationOptions centre_only = sweeps_only;
  centre_only.slide_hypotheses = false;
  const RegistrationResult c = GlobalRegistration(demo_.frame, demo_.mask, centre_only)
                                   .Register(live.frame, both);
  const ObjectError ec = ErrorAtObject(c.dX_CgO, demo_, live);
  std::printf("centre-only sweeps: %s fitness %.3f NCC %.3f, error %.2f mm %.2f deg\n",
              ToString(c.status), c.fitness, c.color_ncc, 1e3 * ec.translation_m,
              ec.rotation_rad * 180 / M_PI);
  EXPECT_TRUE(!c.ok() || ec.translation_m > kTranslationTolerance);
}

TEST(GlobalRegistration, PlainObjectSkipsTheColourGate) {
  SynthBox plain = TaskBox(0.0, 0.0, 0.3);
  plain.texture = 0;
  plain.faces.fill(cv::Vec3b(180, 60, 60));
  const View demo = RenderBox(plain, 1);
  const GlobalRegistration reg(demo.frame, demo.mask);
  EXPECT_FALSE(reg.demo_textured());
  plain.X_WB = Pose(geometry::RotZ(0.3 + 0.35), Eigen::Vector3d(0.06, -0.04, plain.half.z()));
  const View live = RenderBox(plain, 2);
  const RegistrationResult r = reg.Register(live.frame, live.mask);
  ASSERT_TRUE(r.ok()) << ToString(r.status) << ": " << r.message;
  EXPECT_EQ(r.color_ncc, 0.0);  // No texture to correlate.
  const ObjectError e = ErrorAtObject(r.dX_CgO, demo, live);
  EXPECT_LT(e.translation_m, kTranslationTolerance);
  EXPECT_LT(e.rotation_rad, kRotationTolerance);
}

TEST_F(GlobalRegistrationTest, BadInputIsAStatus) {
  const GlobalRegistration reg(demo_.frame, demo_.mask);
  const View live = RenderBox(TaskBox(0.05, 0.0, 0.5), 41);

  const cv::Mat empty = cv::Mat::zeros(live.mask.size(), CV_8UC1);
  EXPECT_EQ(reg.Register(live.frame, empty).status, RegistrationStatus::kEmptyMask);
  EXPECT_EQ(reg.Register(live.frame, cv::Mat()).status, RegistrationStatus::kInvalidInput);
  const cv::Mat half_mask = cv::Mat::zeros(live.mask.rows / 2, live.mask.cols, CV_8UC1);
  EXPECT_EQ(reg.Register(live.frame, half_mask).status, RegistrationStatus::kInvalidInput);
  cv::Mat float_mask;
  live.mask.convertTo(float_mask, CV_32FC1);
  EXPECT_EQ(reg.Register(live.frame, float_mask).status, RegistrationStatus::kInvalidInput);

  camera::RgbdFrame wrong_depth = camera::Clone(live.frame);
  live.frame.depth_m.convertTo(wrong_depth.depth_m, CV_16UC1, 1000.0);
  EXPECT_EQ(reg.Register(wrong_depth, live.mask).status, RegistrationStatus::kInvalidInput);

  const camera::Intrinsics small = TestIntrinsics().Scaled(0.5);
  const RegistrationResult other_size =
      reg.Register(camera::MakeFrame(small), cv::Mat::ones(small.height, small.width, CV_8UC1));
  EXPECT_EQ(other_size.status, RegistrationStatus::kInvalidInput);
  EXPECT_NE(other_size.message.find("640x480"), std::string::npos) << other_size.message;

  // A few pixels of the object only, or the object's pixels without depth.
  cv::Mat tiny = cv::Mat::zeros(live.mask.size(), CV_8UC1);
  cv::Rect box = cv::boundingRect(live.mask);
  tiny(cv::Rect(box.x + box.width / 2, box.y + box.height / 2, 4, 4)).setTo(255);
  EXPECT_EQ(reg.Register(live.frame, tiny).status, RegistrationStatus::kTooFewPoints);
  camera::RgbdFrame no_depth = camera::Clone(live.frame);
  no_depth.depth_m.setTo(0.0f, live.mask);
  EXPECT_EQ(reg.Register(no_depth, live.mask).status, RegistrationStatus::kTooFewPoints);
}

TEST_F(GlobalRegistrationTest, BadDemoThrows) {
  EXPECT_THROW(GlobalRegistration(demo_.frame, cv::Mat()), std::invalid_argument);
  EXPECT_THROW(GlobalRegistration(demo_.frame, cv::Mat::zeros(demo_.mask.size(), CV_8UC1)),
               std::invalid_argument);
  camera::RgbdFrame bad = camera::Clone(demo_.frame);
  bad.rgb = cv::Mat::zeros(bad.rgb.size(), CV_8UC1);
  EXPECT_THROW(GlobalRegistration(bad, demo_.mask), std::invalid_argument);
  GlobalRegistrationOptions o;
  o.voxel_m = 0.0;
  EXPECT_THROW(GlobalRegistration(demo_.frame, demo_.mask, o), std::invalid_argument);
}

TEST(GlobalRegistrationOptions, ValidateNamesTheField) {
  GlobalRegistrationOptions o;
  EXPECT_NO_THROW(o.Validate());
  o.icp_coarse_correspondence_m = 0.001;  // Below the fine distance.
  try {
    o.Validate();
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("GlobalRegistrationOptions.icp_coarse_correspondence_m"),
              std::string::npos)
        << e.what();
  }
  o = GlobalRegistrationOptions();
  o.use_fgr = o.use_ransac = false;
  EXPECT_THROW(o.Validate(), std::invalid_argument);
  o = GlobalRegistrationOptions();
  o.yaw_hypotheses = 0;
  EXPECT_THROW(o.Validate(), std::invalid_argument);
  o = GlobalRegistrationOptions();
  o.min_fitness = 1.5;
  EXPECT_THROW(o.Validate(), std::invalid_argument);
}

// --- Eq. (2) ---

Pose RandomPose(std::mt19937_64& rng, double max_translation) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d axis_angle(u(rng) * 2.0, u(rng) * 2.0, u(rng) * 2.0);
  return Pose(geometry::ExpSO3(axis_angle),
              max_translation * Eigen::Vector3d(u(rng), u(rng), u(rng)));
}

TEST(BottleneckPriorFromGlobal, MovesTheBottleneckWithTheObject) {
  // Exact composition (round-off only).
  constexpr double kExact = 1e-9;
  const std::uint64_t seed = 5;
  std::mt19937_64 rng(seed);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose X_RCg = RandomPose(rng, 1.0);
    const Pose X_RO_demo = RandomPose(rng, 0.5);
    const Pose X_RO_live = RandomPose(rng, 0.5);
    const Pose X_OB = RandomPose(rng, 0.2);  // The bottleneck rigidly attached to the object.
    const Pose X_RB = X_RO_demo * X_OB;
    // Ground-truth δ in Cg: X_CgO_live X_CgO_demo⁻¹.
    const Pose dX_CgO = (X_RCg.inverse() * X_RO_live) * (X_RCg.inverse() * X_RO_demo).inverse();
    const Pose X_RBt = BottleneckPriorFromGlobal(X_RCg, dX_CgO, X_RB);
    EXPECT_TRUE(X_RBt.isApprox(X_RO_live * X_OB, kExact, kExact))
        << "trial " << trial << " seed " << seed;
    // No motion: the demo bottleneck; and a calibration error cancels when nothing moved.
    EXPECT_TRUE(BottleneckPriorFromGlobal(X_RCg * RandomPose(rng, 0.05), Pose::Identity(), X_RB)
                    .isApprox(X_RB, kExact, kExact));
  }
}

TEST(BottleneckPriorFromGlobal, PureTranslationInTheCameraMapsToTheRobotFrame) {
  // Cg looking straight down from 1 m: its x is R's -y, y is R's -x, z is R's -z.
  Eigen::Matrix3d R_RCg;
  R_RCg << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  const Pose X_RCg(R_RCg, Eigen::Vector3d(0.5, 0.0, 1.0));
  const Pose X_RB = Pose::FromTranslation(Eigen::Vector3d(0.4, 0.1, 0.05));
  // The object moved 10 cm along Cg's x, i.e. along R's -y.
  const Pose dX_CgO = Pose::FromTranslation(Eigen::Vector3d(0.1, 0.0, 0.0));
  const Pose X_RBt = BottleneckPriorFromGlobal(X_RCg, dX_CgO, X_RB);
  EXPECT_TRUE(X_RBt.isApprox(Pose::FromTranslation(Eigen::Vector3d(0.4, 0.0, 0.05)), 1e-12, 1e-12));
}

}  // namespace
}  // namespace odil::perception
