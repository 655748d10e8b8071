// odil bench matchers: the paper's Table I protocol (Section IV-A) on rendered data. For each
// benchmark object, the right arm's wrist camera Cw is put by IK at a bottleneck pose looking at
// the object and at 25 4-DoF offsets from it; K noisy images per pose are compared with the
// bottleneck image by perception::WristPoseEstimator (stage two), with SIFT / ORB / AKAZE (and,
// given --weights-dir, the learned XFeat + MNN and XFeat + LighterGlue, docs/learned-matcher.md),
// without RANSAC or weights (the paper's protocol) and with them (odil's stage two). Errors of
// δT^Cw_O against the true wrist-camera poses give CV, ME, CRE and SSE; a second table measures
// the live segmenter (perception::ClusterSegmenter, global camera) against the rendered mask,
// alone and among distractors. docs/bench-matchers.md defines every number.
//
// Ground truth boundary: the estimators get RGB-D frames, the bottleneck mask and intrinsics
// only; this file (the evaluator) reads the true camera poses and masks to score them.

#include <time.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <opencv2/core/utility.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "bench_report.h"
#include "bench_scene.h"
#include "cli_checks.h"
#include "commands.h"
#include "interrupt_guard.h"
#include "odil/config/output_dir.h"
#include "odil/geometry/check.h"
#include "odil/geometry/so3.h"
#include "odil/kinematics/arm_model.h"
#include "odil/kinematics/ik.h"
#include "odil/perception/features.h"
#include "odil/perception/matcher.h"
#include "odil/perception/segmenter.h"
#include "odil/perception/wrist_geometry_estimator.h"
#include "odil/perception/wrist_pose_estimator.h"
#include "odil/perception/xfeat_pipeline.h"
#include "odil/robot/description.h"
#include "odil/sim/world.h"
#include "odil/trial/trial.h"
#include "pose_metrics.h"
#include "progress_line.h"

namespace odil::app {

namespace {

using geometry::Pose;
using Clock = std::chrono::steady_clock;

constexpr double kDegToRad = M_PI / 180.0;

struct BenchMatchersArgs {
  bool quick = false;
  int objects = 0;              // 0: 12, or 2 with --quick.
  int images = 0;               // 0: 10, or 3 with --quick.
  int segmentation_trials = 0;  // 0: 3, or 1 with --quick.
  std::uint64_t seed = 0;
  std::string out;
  bool force = false;
  std::string weights_dir;  // Empty: the learned rows are left out (the weights are the user's).
  std::string config;       // Empty: the defaults.
  bool quiet = false;
  bool verbose = false;
  bool plain = false;  // --plain: world.plain_task_objects for every scene.
  // From --config (or the defaults): each row's stage-two options start from servo.wrist, the
  // rendered worlds use the world section, the segmentation table servo.segmenter.
  perception::WristPoseEstimatorOptions wrist;
  sim::WorldOptions world;
  perception::ClusterSegmenterOptions segmenter;
  perception::WristGeometryOptions geometry;  // servo.geometry: the geometric row.
};

// ---------------------------------------------------------------------------------------------
// Viewpoints: the bottleneck and 25 4-DoF offsets (docs/bench-matchers.md, "Poses").

enum class OffsetKind { kBottleneck, kX, kY, kZ, kYaw, kXyYaw };

struct Viewpoint {
  std::string name;
  OffsetKind kind = OffsetKind::kBottleneck;
  int level = 0;  // 1..5: translation 3·level cm and/or yaw 15·level deg.
  double translation_m = 0.0;
  double yaw_rad = 0.0;
  bool close_region = false;  // Counted in CRE: translation 3-6 cm and/or yaw 15-45 deg.
};

// Paper: "translations ranging from 3 to 15 cm (in 3 cm increments) and rotations from 15° to
// 75° (in 15° increments), resulting in 4-DoF variations", 26 poses with the bottleneck. Five
// levels x five kinds of offset give the 25: translation along x, y and z of R, yaw about the
// vertical through the object, and the diagonal x-y translation combined with that yaw.
std::vector<Viewpoint> MakeViewpoints(const std::vector<int>& levels) {
  std::vector<Viewpoint> v;
  v.push_back({"bottleneck", OffsetKind::kBottleneck, 0, 0.0, 0.0, false});
  const struct {
    OffsetKind kind;
    const char* name;
  } kinds[] = {{OffsetKind::kX, "x"},
               {OffsetKind::kY, "y"},
               {OffsetKind::kZ, "z"},
               {OffsetKind::kYaw, "yaw"},
               {OffsetKind::kXyYaw, "xy+yaw"}};
  for (const int level : levels) {
    for (const auto& k : kinds) {
      Viewpoint p;
      p.kind = k.kind;
      p.level = level;
      const bool translates = k.kind != OffsetKind::kYaw;
      const bool rotates = k.kind == OffsetKind::kYaw || k.kind == OffsetKind::kXyYaw;
      p.translation_m = translates ? 0.03 * level : 0.0;
      p.yaw_rad = rotates ? 15.0 * level * kDegToRad : 0.0;
      // The paper's close region: "translations of 3-6 cm and rotations of 15-45°".
      p.close_region = (!translates || p.translation_m <= 0.06 + 1e-9) &&
                       (!rotates || p.yaw_rad <= 45.0 * kDegToRad + 1e-9);
      char name[64];
      if (k.kind == OffsetKind::kYaw) {
        std::snprintf(name, sizeof(name), "yaw %d deg", 15 * level);
      } else if (k.kind == OffsetKind::kXyYaw) {
        std::snprintf(name, sizeof(name), "xy %d cm + yaw %d deg", 3 * level, 15 * level);
      } else {
        std::snprintf(name, sizeof(name), "%s %d cm", k.name, 3 * level);
      }
      p.name = name;
      v.push_back(p);
    }
  }
  return v;
}

// The wrist camera pose of a viewpoint, from the bottleneck camera pose X_RCwB and the object's
// vertical axis through p_RO: translations in R; yaw about that axis (the camera orbits the
// object, which is what the object turning on the table by -yaw looks like to the camera).
Pose ViewpointCameraPose(const Viewpoint& v, const Pose& X_RCwB, const Eigen::Vector3d& p_RO) {
  const Eigen::Vector3d axis_point(p_RO.x(), p_RO.y(), 0.0);
  const Pose yaw(Eigen::Matrix3d(Eigen::AngleAxisd(v.yaw_rad, Eigen::Vector3d::UnitZ())),
                 axis_point - Eigen::AngleAxisd(v.yaw_rad, Eigen::Vector3d::UnitZ()) * axis_point);
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
  switch (v.kind) {
    case OffsetKind::kBottleneck:
    case OffsetKind::kYaw:
      break;
    case OffsetKind::kX:
      direction = Eigen::Vector3d::UnitX();
      break;
    case OffsetKind::kY:
      direction = Eigen::Vector3d::UnitY();
      break;
    case OffsetKind::kZ:
      direction = Eigen::Vector3d::UnitZ();
      break;
    case OffsetKind::kXyYaw:
      direction = Eigen::Vector3d(1.0, 1.0, 0.0).normalized();
      break;
  }
  return Pose::FromTranslation(v.translation_m * direction) * yaw * X_RCwB;
}

// The bottleneck: the camera 0.28 m above the table, 0.10 m behind the object (towards the
// robot), looking at a point 5 cm above the object's base: ~0.3 m from the object, the distance
// at which the paper's D405 works, and oblique enough to see a side face. Alternatives turn the
// approach about the object if IK cannot reach the first.
std::vector<Pose> BottleneckCandidates(const Eigen::Vector3d& p_RO) {
  std::vector<Pose> out;
  const Eigen::Vector3d target = p_RO + Eigen::Vector3d(0.0, 0.0, 0.05);
  for (const double azimuth_deg : {0.0, 30.0, -30.0, 60.0, -60.0}) {
    const Eigen::Vector3d back =
        Eigen::AngleAxisd(azimuth_deg * kDegToRad, Eigen::Vector3d::UnitZ()) *
        Eigen::Vector3d(-0.10, 0.0, 0.0);
    out.push_back(sim::LookAt(Eigen::Vector3d(p_RO.x(), p_RO.y(), 0.28) + back, target));
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Estimators: 3 detectors x {paper protocol, odil's stage two}.

// Features of the current live image, shared by the two estimators of one detector: the
// pipelines are identical up to matching, so extracting once halves the benchmark's cost. The
// driver bumps `generation` for every new image (and before building an estimator, so the
// bottleneck is never served from the cache).
struct SharedFeatures {
  std::uint64_t generation = 0;
  std::uint64_t cached_generation = ~std::uint64_t{0};
  cv::Rect cached_roi;
  perception::FeatureSet cached;
};

class SharingExtractor final : public perception::FeatureExtractor {
 public:
  SharingExtractor(std::unique_ptr<perception::FeatureExtractor> inner,
                   std::shared_ptr<SharedFeatures> shared)
      : inner_(std::move(inner)), shared_(std::move(shared)) {}
  std::string name() const override { return inner_->name(); }
  perception::FeatureSet Extract(const cv::Mat& rgb, const cv::Mat& mask) override {
    return ExtractInRoi(rgb, cv::Rect(), mask);
  }
  perception::FeatureSet ExtractInRoi(const cv::Mat& rgb, const cv::Rect& roi,
                                      const cv::Mat& mask) override {
    if (mask.empty() && shared_->cached_generation == shared_->generation &&
        shared_->cached_roi == roi) {
      return shared_->cached;
    }
    perception::FeatureSet set = inner_->ExtractInRoi(rgb, roi, mask);
    if (mask.empty()) {
      shared_->cached = set;
      shared_->cached_roi = roi;
      shared_->cached_generation = shared_->generation;
    }
    return set;
  }

 private:
  std::unique_ptr<perception::FeatureExtractor> inner_;
  std::shared_ptr<SharedFeatures> shared_;
};

struct MethodSpec {
  std::string detector;  // FeatureOptions::type ("" for the geometric row).
  std::string matcher;   // MatcherOptions::type.
  std::string label;     // Table row.
  bool ransac_and_weights = false;
  /// The wrist geometric measurement (WristGeometryEstimator: the shape by point-to-plane ICP
  /// and the outline), started from the truth moved by a stage-1 prior's error (GeometryGuess).
  bool geometry = false;
};

// The classical rows, then (with weights) the learned ones. The rows of one detector share its
// features (SharingExtractor); the first of them pays the extraction the others reuse.
std::vector<MethodSpec> Methods(bool learned) {
  struct Pipeline {
    const char* detector;
    const char* matcher;
    const char* label;
  };
  std::vector<Pipeline> pipelines = {{"sift", "mnn_ratio", "SIFT+MNN/ratio"},
                                     {"orb", "mnn_ratio", "ORB+MNN/ratio"},
                                     {"akaze", "mnn_ratio", "AKAZE+MNN/ratio"}};
  if (learned) {
    pipelines.push_back({"xfeat", "xfeat_mnn", "XFeat+MNN"});
    pipelines.push_back({"xfeat", "lighterglue", "XFeat+LighterGlue"});
  }
  std::vector<MethodSpec> m;
  for (const Pipeline& p : pipelines) {
    m.push_back({p.detector, p.matcher, p.label, false, false});  // The paper's protocol.
    m.push_back({p.detector, p.matcher, p.label, true, false});
  }
  m.push_back({"", "", "Shape+outline (guess 1 cm, 3 deg off)", false, true});
  return m;
}

// The geometric row's guess: the true δ moved by 1 cm along a random direction and turned by 3°
// about a random axis, the size of a stage-1 prior's error (docs/stage1.md). ICP is local: it
// refines a guess, it does not find the object; the servo gives it the UKF's estimate or the
// prior. Seeded per image, so every run draws the same guesses.
Pose GeometryGuess(const Pose& X_CwCwB_true, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Vector3d shift(normal(rng), normal(rng), normal(rng));
  const Eigen::Vector3d axis(normal(rng), normal(rng), normal(rng));
  constexpr double kShiftM = 0.01, kTurnRad = 3.0 * kDegToRad;
  return Pose(geometry::ExpSO3(kTurnRad * axis.normalized()) * X_CwCwB_true.rotation(),
              X_CwCwB_true.translation() + kShiftM * shift.normalized());
}

perception::WristPoseEstimatorOptions EstimatorOptions(const MethodSpec& m,
                                                       const BenchMatchersArgs& args) {
  const std::string& weights_dir = args.weights_dir;
  perception::WristPoseEstimatorOptions o = args.wrist;
  o.features.type = m.detector;
  o.matcher.type = m.matcher;
  // Read only by the learned types; the classical ones ignore it.
  o.features.weights_dir = weights_dir;
  o.matcher.weights_dir = weights_dir;
  // Table I: "without RANSAC or weights"; odil's stage two uses both (docs/stage2.md).
  o.use_ransac = m.ransac_and_weights;
  o.use_weights = m.ransac_and_weights;
  return o;
}

// ---------------------------------------------------------------------------------------------
// Samples and metrics.

struct Sample {
  bool ok = false;
  RelativePoseError error;  // Of the estimate, or of the identity if it failed.
  int matches = 0;          // After unidirectional filtering.
  int inliers = 0;
  perception::WristEstimateTiming timing;
};

// samples[method][object][viewpoint] = K samples (empty if the viewpoint was unreachable).
using SampleGrid = std::vector<std::vector<std::vector<std::vector<Sample>>>>;

struct MethodSummary {
  std::int64_t estimates = 0;
  double fail_percent = 0.0;
  double t_cv = 0.0, t_me = 0.0, t_cre = 0.0, t_cre_std = 0.0, t_sse = 0.0, t_sse_std = 0.0;
  double r_cv = 0.0, r_me = 0.0, r_cre = 0.0, r_cre_std = 0.0, r_sse = 0.0, r_sse_std = 0.0;
  double features_ms = 0.0, matching_ms = 0.0, lifting_ms = 0.0, ransac_ms = 0.0;
  double total_cpu_ms = 0.0, total_ms = 0.0;
  double median_matches = 0.0, median_inliers = 0.0;
};

MethodSummary Summarise(const std::vector<std::vector<std::vector<Sample>>>& grid,
                        const std::vector<Viewpoint>& viewpoints) {
  MethodSummary s;
  std::vector<double> cv_t, cv_r, me_t, me_r, cre_t, cre_r, sse_t, sse_r;
  std::vector<double> features, matching, lifting, ransac, total_cpu, total, matches, inliers;
  std::int64_t failures = 0;
  for (const auto& object : grid) {
    for (std::size_t v = 0; v < object.size(); ++v) {
      const std::vector<Sample>& samples = object[v];
      if (samples.empty()) continue;
      std::vector<double> t, r;
      for (const Sample& x : samples) {
        t.push_back(x.error.translation_cm);
        r.push_back(x.error.rotation_deg);
        failures += !x.ok;
        ++s.estimates;
        features.push_back(x.timing.features_cpu_ms);
        matching.push_back(x.timing.matching_cpu_ms);
        lifting.push_back(x.timing.lifting_cpu_ms);
        ransac.push_back(x.timing.ransac_cpu_ms);
        total_cpu.push_back(x.timing.total_cpu_ms);
        total.push_back(x.timing.total_ms);
        matches.push_back(x.matches);
        inliers.push_back(x.inliers);
      }
      // CV per (object, viewpoint), over its K images; a pose where every estimate is exact
      // (mean 0) has no CV and is left out of the average.
      const double ct = CoefficientOfVariation(t), cr = CoefficientOfVariation(r);
      if (std::isfinite(ct)) cv_t.push_back(ct);
      if (std::isfinite(cr)) cv_r.push_back(cr);
      me_t.push_back(Mean(t));
      me_r.push_back(Mean(r));
      if (viewpoints[v].close_region) {
        cre_t.insert(cre_t.end(), t.begin(), t.end());
        cre_r.insert(cre_r.end(), r.begin(), r.end());
      }
      if (viewpoints[v].kind == OffsetKind::kBottleneck) {
        sse_t.insert(sse_t.end(), t.begin(), t.end());
        sse_r.insert(sse_r.end(), r.begin(), r.end());
      }
    }
  }
  s.fail_percent = s.estimates > 0 ? 100.0 * static_cast<double>(failures) / s.estimates : NAN;
  s.t_cv = Mean(cv_t);
  s.r_cv = Mean(cv_r);
  s.t_me = Mean(me_t);
  s.r_me = Mean(me_r);
  s.t_cre = Mean(cre_t);
  s.t_cre_std = SampleStdDev(cre_t);
  s.r_cre = Mean(cre_r);
  s.r_cre_std = SampleStdDev(cre_r);
  s.t_sse = Mean(sse_t);
  s.t_sse_std = SampleStdDev(sse_t);
  s.r_sse = Mean(sse_r);
  s.r_sse_std = SampleStdDev(sse_r);
  s.features_ms = Mean(features);
  s.matching_ms = Mean(matching);
  s.lifting_ms = Mean(lifting);
  s.ransac_ms = Mean(ransac);
  s.total_cpu_ms = Mean(total_cpu);
  s.total_ms = Mean(total);
  s.median_matches = Percentile(matches, 50);
  s.median_inliers = Percentile(inliers, 50);
  return s;
}

// ---------------------------------------------------------------------------------------------
// Segmentation trials.

enum class SegCondition { kAlone, kDistractors, kSimilar };
const char* ToString(SegCondition c) {
  switch (c) {
    case SegCondition::kAlone:
      return "alone";
    case SegCondition::kDistractors:
      return "2 other objects";
    case SegCondition::kSimilar:
      return "2 other + 1 similar";
  }
  return "?";
}

struct SegSample {
  bool ok = false;
  double iou = 0.0;  // 0 for a failed segmentation.
  double time_ms = 0.0;
  std::string status;
};

double Iou(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty()) return 0.0;
  cv::Mat inter, uni;
  cv::bitwise_and(a != 0, b != 0, inter);
  cv::bitwise_or(a != 0, b != 0, uni);
  const int u = cv::countNonZero(uni);
  return u == 0 ? 0.0 : static_cast<double>(cv::countNonZero(inter)) / u;
}

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * (static_cast<double>(rng() >> 11) * 0x1.0p-53);
}

// Random free spots on the table, at least kMinSpacing from each other and from `taken`.
constexpr double kMinSpacingM = 0.20;  // Centre to centre: the largest objects' half-diagonals.
std::vector<Eigen::Vector2d> FreeSpots(int count, std::vector<Eigen::Vector2d> taken,
                                       std::mt19937_64& rng) {
  std::vector<Eigen::Vector2d> out;
  for (int attempt = 0; attempt < 10000 && static_cast<int>(out.size()) < count; ++attempt) {
    // The part of the table the global camera sees well and the arms do not cover at home.
    const Eigen::Vector2d p(Uniform(rng, 0.22, 0.62), Uniform(rng, -0.38, 0.25));
    bool free = true;
    for (const auto& q : taken) free = free && (p - q).norm() >= kMinSpacingM;
    if (!free) continue;
    out.push_back(p);
    taken.push_back(p);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------

// Sets OpenCV's thread count for its lifetime and restores the previous one.
class OpenCvThreads {
 public:
  explicit OpenCvThreads(int n) : previous_(cv::getNumThreads()) { cv::setNumThreads(n); }
  ~OpenCvThreads() { cv::setNumThreads(previous_); }
  OpenCvThreads(const OpenCvThreads&) = delete;
  OpenCvThreads& operator=(const OpenCvThreads&) = delete;

 private:
  int previous_;
};

double SecondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

void Run(BenchMatchersArgs args) {
  // Ctrl-C or SIGTERM: checked at each object and viewpoint and inside each world's
  // construction; the output folder's staging and lock go with the exception.
  const InterruptGuard interrupt;
  const trial::TrialOptions effective = LoadConfigOrDefaults(args.config);
  args.wrist = effective.servo.wrist;
  args.world = effective.world;
  args.world.stop = &InterruptGuard::flag();
  args.segmenter = effective.servo.segmenter;
  args.geometry = effective.servo.geometry;
  if (args.plain) args.world.plain_task_objects = true;
  const int num_objects = args.objects > 0 ? args.objects : (args.quick ? 2 : 12);
  const int num_images = args.images > 0 ? args.images : (args.quick ? 3 : 10);
  const int seg_trials =
      args.segmentation_trials > 0 ? args.segmentation_trials : (args.quick ? 1 : 3);
  const std::vector<int> levels =
      args.quick ? std::vector<int>{2, 5} : std::vector<int>{1, 2, 3, 4, 5};
  // Check the output folder first: never compute for minutes and then refuse to write.
  std::optional<config::OutputDir> out;
  if (!args.out.empty()) out.emplace(args.out, args.force);

  std::vector<std::string> argv = {"odil", "bench", "matchers"};
  if (args.quick) argv.push_back("--quick");
  if (args.plain) argv.push_back("--plain");
  argv.insert(argv.end(), {"--objects", std::to_string(num_objects), "--images",
                           std::to_string(num_images), "--segmentation-trials",
                           std::to_string(seg_trials), "--seed", std::to_string(args.seed)});
  if (!args.out.empty()) {
    argv.insert(argv.end(), {"--out", args.out});
    if (args.force) argv.push_back("--force");
  }
  if (!args.weights_dir.empty()) argv.insert(argv.end(), {"--weights-dir", args.weights_dir});
  if (!args.config.empty()) argv.insert(argv.end(), {"--config", args.config});
  const std::string command = ShellJoin(argv);
  const std::vector<Viewpoint> viewpoints = MakeViewpoints(levels);
  const bool learned = !args.weights_dir.empty();
  const std::vector<MethodSpec> methods = Methods(learned);
  // Load the learned models once before any rendering: a missing or wrong file is a one-line
  // error naming --weights-dir and the file, not a failure minutes into the run.
  for (const MethodSpec& m : methods) {
    if (m.geometry) {
      args.geometry.Validate();  // Read from --config: a bad value is the user's.
      continue;
    }
    if (m.detector != "xfeat") continue;
    try {
      const perception::WristPoseEstimatorOptions o = EstimatorOptions(m, args);
      o.Validate();
      perception::ValidateFeatureMatcherPair(o.features, o.matcher);
      (void)perception::MakeFeatureExtractor(o.features);
      (void)perception::MakeMatcher(o.matcher);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("--weights-dir: ") + e.what());
    }
  }
  const std::string load_before = LoadAverage();
  std::printf("%s\n%d objects, %zu viewpoints, %d images per viewpoint, seed %llu\n\n",
              command.c_str(), num_objects, viewpoints.size(), num_images,
              static_cast<unsigned long long>(args.seed));
  std::fflush(stdout);

  const robot::RobotDescription robot_description = robot::DefaultRobotDescription();
  const kinematics::IkSolver ik(
      kinematics::ArmModel::FromDescription(robot_description, robot::Arm::kRight));
  const robot::ArmJoints q_home_right = ik.model().home();

  SampleGrid grid(methods.size(),
                  std::vector<std::vector<std::vector<Sample>>>(
                      num_objects, std::vector<std::vector<Sample>>(viewpoints.size())));
  std::map<SegCondition, std::vector<SegSample>> seg;
  std::vector<std::string> skipped;      // Objects without a usable bottleneck.
  std::vector<std::string> unreachable;  // "object: viewpoint" IK could not reach.
  nlohmann::json per_object = nlohmann::json::array();
  std::vector<double> visible_fraction_by_view(viewpoints.size(), 0.0);
  std::vector<int> visible_count_by_view(viewpoints.size(), 0);

  const auto t_start = Clock::now();
  const ProgressLine progress(args.quiet     ? ProgressLine::kQuiet
                              : args.verbose ? ProgressLine::kVerbose
                                             : ProgressLine::kNormal,
                              "[bench matchers] ");
  const std::int64_t total_images =
      static_cast<std::int64_t>(num_objects) * viewpoints.size() * num_images;
  std::int64_t images_done = 0;

  for (int obj = 0; obj < num_objects; ++obj) {
    const BenchObjectSpec target = BenchObjectByIndex(obj);
    // Distractors for the segmentation table: two other objects, and a "similar-looking" one:
    // the same asset (shape, kind of print) with another print.
    BenchObjectSpec similar = target;
    similar.texture_seed_offset += 500;
    similar.label = target.label + " (other print)";
    const std::vector<BenchObjectSpec> distractors = {BenchObjectByIndex(obj + 1),
                                                      BenchObjectByIndex(obj + 5), similar};
    sim::WorldOptions world_options = args.world;
    world_options.seed = args.seed * 1000 + static_cast<std::uint64_t>(obj);
    const auto stop_if_interrupted = [&] {
      StopIfInterrupted(interrupt, "bench matchers", static_cast<std::size_t>(images_done),
                        static_cast<std::size_t>(total_images), "images");
    };
    stop_if_interrupted();
    std::optional<sim::World> built;
    try {
      built.emplace(robot_description, MakeBenchScene(target, distractors), world_options);
    } catch (const sim::WorldBuildInterrupted&) {
      stop_if_interrupted();
      throw;
    }
    sim::World& world = *built;
    const int wrist = FindWristCamera(world, robot::Arm::kRight);
    ODIL_CHECK(wrist >= 0, "the default robot has a right wrist camera");
    const Pose X_ECw = world.TrueCameraExtrinsics(wrist);
    const Pose X_RO = BenchObjectPose(obj);
    world.SetObjectPose("target", X_RO);

    // Bottleneck: the candidate from which IK reaches the most viewpoints (the first that
    // reaches all of them). Planned on the target poses; the truth is read from the world after.
    std::optional<Pose> X_RCwB_target;
    std::vector<std::optional<robot::ArmJoints>> q_views;
    int best_reached = -1;
    for (const Pose& candidate : BottleneckCandidates(X_RO.translation())) {
      std::vector<std::optional<robot::ArmJoints>> plan(viewpoints.size());
      robot::ArmJoints q_b = q_home_right;
      if (!SolveWristCameraPose(ik, candidate, X_ECw, q_home_right, &q_b)) continue;
      int reached = 0;
      robot::ArmJoints q_previous = q_b;
      for (std::size_t v = 0; v < viewpoints.size(); ++v) {
        robot::ArmJoints q = q_b;
        if (viewpoints[v].kind != OffsetKind::kBottleneck) {
          const Pose X_RCw_target =
              ViewpointCameraPose(viewpoints[v], candidate, X_RO.translation());
          // Seeded from the previous viewpoint of the sweep, else from the bottleneck: nearby
          // configurations on one IK branch.
          if (!SolveWristCameraPose(ik, X_RCw_target, X_ECw, q_previous, &q) &&
              !SolveWristCameraPose(ik, X_RCw_target, X_ECw, q_b, &q)) {
            continue;
          }
        }
        q_previous = q;
        plan[v] = q;
        ++reached;
      }
      if (reached > best_reached) {
        best_reached = reached;
        X_RCwB_target = candidate;
        q_views = plan;
      }
      if (reached == static_cast<int>(viewpoints.size())) break;
    }
    if (!X_RCwB_target) {
      skipped.push_back(target.label + ": no bottleneck pose reachable");
      images_done += static_cast<std::int64_t>(viewpoints.size()) * num_images;
      continue;
    }
    const robot::ArmJoints q_bottleneck = *q_views[0];
    world.ResetArm(robot::Arm::kRight, q_bottleneck);
    // The demonstration's bottleneck image I^B_Cw and its object mask (the demo records both).
    sim::Capture bottleneck = world.CaptureCamera(wrist, /*with_labels=*/true);
    const Pose X_RCwB = world.TrueCameraPoseInRobot(wrist);
    if (cv::countNonZero(bottleneck.task_mask) == 0) {
      skipped.push_back(target.label + ": not visible at the bottleneck");
      images_done += static_cast<std::int64_t>(viewpoints.size()) * num_images;
      continue;
    }
    const double bottleneck_pixels = cv::countNonZero(bottleneck.task_mask);

    // Stage two's timings are thread CPU times; OpenCV's worker threads (SIFT's pyramid, the
    // XFeat backbone's convolutions in OpenCV DNN) would escape them. One OpenCV thread makes
    // the CPU columns the whole cost on one core (and the 2-core machine is shared anyway).
    // Restored before the segmentation below, which is measured as before.
    std::optional<OpenCvThreads> one_thread(std::in_place, 1);
    std::map<std::string, std::shared_ptr<SharedFeatures>> shared;
    std::vector<std::unique_ptr<perception::WristPoseEstimator>> estimators;
    std::unique_ptr<perception::WristGeometryEstimator> geometric;
    for (const MethodSpec& m : methods) {
      if (m.geometry) {
        estimators.push_back(nullptr);
        geometric = std::make_unique<perception::WristGeometryEstimator>(
            bottleneck.frame, bottleneck.task_mask, args.geometry);
        continue;
      }
      auto& cache = shared[m.detector];
      if (!cache) cache = std::make_shared<SharedFeatures>();
      ++cache->generation;
      const perception::WristPoseEstimatorOptions options = EstimatorOptions(m, args);
      estimators.push_back(std::make_unique<perception::WristPoseEstimator>(
          bottleneck.frame, bottleneck.task_mask, options,
          std::make_unique<SharingExtractor>(perception::MakeFeatureExtractor(options.features),
                                             cache),
          perception::MakeMatcher(options.matcher)));
    }

    for (std::size_t v = 0; v < viewpoints.size(); ++v) {
      stop_if_interrupted();
      const Viewpoint& view = viewpoints[v];
      if (!q_views[v]) {
        unreachable.push_back(target.label + ": " + view.name);
        images_done += num_images;
        continue;
      }
      const robot::ArmJoints q = *q_views[v];
      world.ResetArm(robot::Arm::kRight, q);
      // Ground truth (Eq. 3 with true poses: the object did not move, so the test bottleneck is
      // the demo's): δ = X_CwCwB = X_RCw⁻¹ X_RCwB.
      const Pose X_CwCwB_true = world.TrueCameraPoseInRobot(wrist).inverse() * X_RCwB;
      const RelativePoseError identity_error =
          ComputeRelativePoseError(Pose::Identity(), X_CwCwB_true);
      for (int k = 0; k < num_images; ++k) {
        // Every capture draws new depth and RGB noise from the world's seeded noise stream.
        const sim::Capture live = world.CaptureCamera(wrist, /*with_labels=*/k == 0);
        if (k == 0) {
          visible_fraction_by_view[v] += cv::countNonZero(live.task_mask) / bottleneck_pixels;
          ++visible_count_by_view[v];
        }
        for (auto& [name, cache] : shared) ++cache->generation;
        // The timing of the row that extracted each detector's features for this image.
        std::map<std::string, perception::WristEstimateTiming> first_of_detector;
        for (std::size_t m = 0; m < methods.size(); ++m) {
          if (methods[m].geometry) {
            const std::uint64_t seed =
                (args.seed * 1000003 + static_cast<std::uint64_t>(obj)) * 1009 + v * 101 +
                static_cast<std::uint64_t>(k);
            const Pose guess = GeometryGuess(X_CwCwB_true, seed);
            const perception::WristGeometryEstimate e = geometric->Estimate(live.frame, guess);
            Sample s;
            s.ok = e.ok();
            // A refused measurement leaves the filter at its guess: that is its error.
            s.error = ComputeRelativePoseError(e.ok() ? e.X_CwCwB : guess, X_CwCwB_true);
            s.timing.total_ms = e.total_ms;
            s.timing.total_cpu_ms = e.total_ms;  // One library thread (random_seed.h).
            grid[m][obj][v].push_back(s);
            continue;
          }
          const perception::WristEstimate e = estimators[m]->Estimate(live.frame);
          Sample s;
          s.ok = e.ok();
          // A failed estimate is the identity (Estimate's contract): the controller would not
          // move, and the error is the whole displacement. It stays in every mean.
          s.error = e.ok() ? ComputeRelativePoseError(e.X_CwCwB, X_CwCwB_true) : identity_error;
          s.matches = e.num_unidirectional;
          s.inliers = e.ok() ? e.num_inliers : 0;
          s.timing = e.timing;
          const auto first = first_of_detector.find(methods[m].detector);
          if (first == first_of_detector.end()) {
            first_of_detector.emplace(methods[m].detector, e.timing);
          } else {
            // This row reused the features of the detector's first row: count that extraction.
            const perception::WristEstimateTiming& f = first->second;
            s.timing.total_ms += f.features_ms - e.timing.features_ms;
            s.timing.total_cpu_ms += f.features_cpu_ms - e.timing.features_cpu_ms;
            s.timing.features_ms = f.features_ms;
            s.timing.features_cpu_ms = f.features_cpu_ms;
          }
          grid[m][obj][v].push_back(s);
        }
        ++images_done;
      }
      const double t_s = SecondsSince(t_start);
      // ETA from the images done so far (segmentation, a few % of the time, is not counted).
      const double eta_s = images_done > 0 ? t_s / images_done * (total_images - images_done) : NAN;
      char line[256];
      std::snprintf(
          line, sizeof(line),
          "%lld/%lld images, elapsed %s, ETA %s | object %d/%d (%s), viewpoint %zu/%zu (%s)",
          static_cast<long long>(images_done), static_cast<long long>(total_images),
          DurationText(t_s).c_str(), DurationText(eta_s).c_str(), obj + 1, num_objects,
          target.label.c_str(), v + 1, viewpoints.size(), view.name.c_str());
      progress.Update(line);
    }

    nlohmann::json object_json = {{"object", target.label},
                                  {"X_RO_xyz", {X_RO.translation().x(), X_RO.translation().y()}},
                                  {"rows", nlohmann::json::array()}};
    for (std::size_t m = 0; m < methods.size(); ++m) {
      const MethodSummary s = Summarise({grid[m][obj]}, viewpoints);
      object_json["rows"].push_back({{"method", methods[m].label},
                                     {"ransac_and_weights", methods[m].ransac_and_weights},
                                     {"fail_percent", s.fail_percent},
                                     {"translation_me_cm", s.t_me},
                                     {"rotation_me_deg", s.r_me},
                                     {"translation_sse_cm", s.t_sse},
                                     {"rotation_sse_deg", s.r_sse}});
    }
    per_object.push_back(object_json);

    one_thread.reset();
    // --- Segmentation: the global camera, the arm out of the way (home). ---
    world.ResetArm(robot::Arm::kRight, q_home_right);
    world.SetObjectPose("target", X_RO);
    for (std::size_t d = 0; d < distractors.size(); ++d) {
      world.SetObjectPose("distractor" + std::to_string(d), ParkedPose(static_cast<int>(d)));
    }
    const sim::Capture demo = world.CaptureCamera(0, /*with_labels=*/true);
    std::unique_ptr<perception::ClusterSegmenter> segmenter;
    try {
      segmenter = std::make_unique<perception::ClusterSegmenter>(demo.frame, demo.task_mask,
                                                                 args.segmenter);
    } catch (const std::invalid_argument& e) {
      skipped.push_back(target.label + ": segmenter not built (" + e.what() + ")");
    }
    std::mt19937_64 rng(args.seed * 7919 + static_cast<std::uint64_t>(obj));
    for (int trial = 0; trial < seg_trials && segmenter; ++trial) {
      // The object slid by 3-15 cm and turned by up to ±60° (stage one's test range).
      const double slide_m = Uniform(rng, 0.03, 0.15), direction = Uniform(rng, -M_PI, M_PI);
      const double turn_rad = Uniform(rng, -60.0, 60.0) * kDegToRad;
      const Eigen::Vector3d p_live =
          X_RO.translation() +
          slide_m * Eigen::Vector3d(std::cos(direction), std::sin(direction), 0);
      const Pose X_RO_live(Eigen::Matrix3d(Eigen::AngleAxisd(turn_rad, Eigen::Vector3d::UnitZ()) *
                                           X_RO.rotation_matrix()),
                           p_live);
      const std::vector<Eigen::Vector2d> spots =
          FreeSpots(3, {p_live.head<2>(), X_RO.translation().head<2>()}, rng);
      std::vector<double> spot_yaw_rad;
      for (std::size_t d = 0; d < spots.size(); ++d)
        spot_yaw_rad.push_back(Uniform(rng, -M_PI, M_PI));
      for (const SegCondition condition :
           {SegCondition::kAlone, SegCondition::kDistractors, SegCondition::kSimilar}) {
        world.SetObjectPose("target", X_RO_live);
        const int placed = condition == SegCondition::kAlone         ? 0
                           : condition == SegCondition::kDistractors ? 2
                                                                     : 3;
        for (int d = 0; d < 3; ++d) {
          Pose X_RD = ParkedPose(d);
          if (d < placed && d < static_cast<int>(spots.size())) {
            X_RD = Pose(Eigen::Matrix3d(Eigen::AngleAxisd(spot_yaw_rad[static_cast<std::size_t>(d)],
                                                          Eigen::Vector3d::UnitZ())),
                        Eigen::Vector3d(spots[d].x(), spots[d].y(), 0.0));
          }
          world.SetObjectPose("distractor" + std::to_string(d), X_RD);
        }
        const sim::Capture live = world.CaptureCamera(0, /*with_labels=*/true);
        const perception::SegmentationResult r = segmenter->Segment(live.frame);
        SegSample s;
        s.ok = r.ok();
        s.iou = r.ok() ? Iou(r.mask, live.task_mask) : 0.0;
        s.time_ms = r.timings.total_ms;
        s.status = perception::ToString(r.status);
        seg[condition].push_back(s);
      }
    }
    progress.Detail("object " + std::to_string(obj + 1) + "/" + std::to_string(num_objects) + " (" +
                    target.label + "): segmentation done, " + DurationText(SecondsSince(t_start)));
  }
  // Skipped objects and unreachable viewpoints count as done: the last line is complete.
  progress.Update(std::to_string(total_images) + "/" + std::to_string(total_images) +
                  " images, elapsed " + DurationText(SecondsSince(t_start)) + ", ETA 0 s");
  progress.Finish();
  const double elapsed_s = SecondsSince(t_start);

  // --- Tables ---
  BenchTable accuracy("Stage-two relative pose dT^Cw_O (paper Table I protocol, rendered)",
                      {{"method"},
                       {"RANSAC+weights"},
                       {"estimates"},
                       {"fail", "%", 1},
                       {"t CV", "", 2},
                       {"t ME", "cm", 2},
                       {"t CRE", "cm", 2},
                       {"t CRE std", "cm", 2},
                       {"t SSE", "cm", 2},
                       {"t SSE std", "cm", 2},
                       {"r CV", "", 2},
                       {"r ME", "deg", 2},
                       {"r CRE", "deg", 2},
                       {"r CRE std", "deg", 2},
                       {"r SSE", "deg", 2},
                       {"r SSE std", "deg", 2},
                       {"FPS", "", 1}});
  BenchTable timing("Stage-two estimate: time per part (mean thread CPU ms per estimate)",
                    {{"method"},
                     {"RANSAC+weights"},
                     {"features", "ms", 2},
                     {"matching", "ms", 2},
                     {"lifting", "ms", 3},
                     {"RANSAC/Kabsch", "ms", 3},
                     {"total cpu", "ms", 2},
                     {"total wall", "ms", 2},
                     {"FPS cpu", "", 1},
                     {"FPS wall", "", 1},
                     {"median matches"},
                     {"median inliers"}});
  accuracy.SetCommand(command);
  timing.SetCommand(command);
  nlohmann::json rows_json = nlohmann::json::array();
  for (std::size_t m = 0; m < methods.size(); ++m) {
    const MethodSummary s = Summarise(grid[m], viewpoints);
    const std::string ransac = methods[m].geometry             ? "n/a"
                               : methods[m].ransac_and_weights ? "yes"
                                                               : "no (paper)";
    accuracy.AddRow({methods[m].label, ransac, s.estimates, s.fail_percent, s.t_cv, s.t_me, s.t_cre,
                     s.t_cre_std, s.t_sse, s.t_sse_std, s.r_cv, s.r_me, s.r_cre, s.r_cre_std,
                     s.r_sse, s.r_sse_std, 1e3 / s.total_ms});
    timing.AddRow({methods[m].label, ransac, s.features_ms, s.matching_ms, s.lifting_ms,
                   s.ransac_ms, s.total_cpu_ms, s.total_ms, 1e3 / s.total_cpu_ms, 1e3 / s.total_ms,
                   static_cast<std::int64_t>(std::lround(s.median_matches)),
                   static_cast<std::int64_t>(std::lround(s.median_inliers))});
  }
  int reachable_views = 0;
  for (int obj = 0; obj < num_objects; ++obj) {
    for (std::size_t v = 0; v < viewpoints.size(); ++v) reachable_views += !grid[0][obj][v].empty();
  }
  int close_views = 0;
  for (const Viewpoint& v : viewpoints) close_views += v.close_region;
  accuracy.AddNote(std::to_string(num_objects) + " objects x " + std::to_string(viewpoints.size()) +
                   " viewpoints (bottleneck + " + std::to_string(viewpoints.size() - 1) +
                   " offsets; " + std::to_string(reachable_views) +
                   " object-viewpoints reached by IK) x " + std::to_string(num_images) +
                   " noisy D405 images (848x480); errors of dT^Cw_O = X_CwCwB against the true "
                   "wrist-camera poses: t = |t_est - t_true| (cm), r = angle of R_est R_true^-1 "
                   "(deg).");
  accuracy.AddNote(
      "CV: std/mean of the error over the images of one viewpoint, averaged over viewpoints; "
      "ME: mean error per viewpoint, averaged over all viewpoints; CRE: mean and std over every "
      "estimate at the " +
      std::to_string(close_views) +
      " close-region viewpoints (3-6 cm and/or 15-45 deg); SSE: mean and std over every "
      "estimate at the bottleneck pose.");
  accuracy.AddNote(
      "A failed estimate counts as the identity (no motion: its error is the whole "
      "displacement, 0 at the bottleneck) in every mean and std, and in 'fail'. FPS: 1000 / mean "
      "wall ms per estimate on this machine (see the timing table).");
  accuracy.AddNote(
      "Shape+outline: the wrist geometric measurement (servo.geometry: point-to-plane ICP of the "
      "bottleneck object's depth and its outline by colour, docs/stage2.md), started from the "
      "true dT moved by 1 cm and turned by 3 deg (a stage-1 prior's error; ICP refines a guess, "
      "it does not find the object). A refused measurement counts as that guess (the filter "
      "keeps its estimate), not the identity. Its timing is wall time on one thread." +
      std::string(args.plain ? " Objects plain (--plain): one colour, no print."
                             : " Objects printed (--plain draws them in one colour)."));
  timing.AddNote(
      "Thread CPU time with one OpenCV thread (cv::setNumThreads(1)), features on the whole "
      "848x480 frame, at most 500 features; SIFT/ORB/AKAZE at downscale 0.5 with brute-force "
      "mutual-NN + ratio 0.8 (docs/stage2.md). Features are extracted once per image and "
      "shared by the rows of a detector; every row counts that extraction's time.");
  if (learned) {
    timing.AddNote(
        "XFeat: OpenCV DNN backbone at input scale 0.75 (the whole frame fits the 640x640 "
        "input), top 500 keypoints by score; XFeat+MNN: mutual NN with cosine > 0.82; "
        "LighterGlue (Eigen, 3 layers): assignment probability > 0.1, the probabilities are "
        "the Kabsch weights (docs/learned-matcher.md).");
  } else {
    accuracy.AddNote(
        "XFeat+MNN and XFeat+LighterGlue rows omitted: no --weights-dir given (the learned "
        "models' weights are the user's files, never shipped; docs/learned-matcher.md).");
  }
  std::string unreachable_text;
  for (const std::string& u : unreachable) {
    unreachable_text += (unreachable_text.empty() ? "" : "; ") + u;
  }
  if (!unreachable.empty()) {
    accuracy.AddNote(
        "Viewpoints IK could not reach (left out of every metric): " + unreachable_text + ".");
  }
  for (const std::string& s : skipped) accuracy.AddNote("Skipped: " + s + ".");

  BenchTable segmentation("Live segmentation (ClusterSegmenter, global D415) vs the rendered mask",
                          {{"scene"},
                           {"trials"},
                           {"ok", "%", 1},
                           {"IoU mean", "", 3},
                           {"IoU median", "", 3},
                           {"IoU min", "", 3},
                           {"IoU < 0.5", "%", 1},
                           {"median time", "ms", 1}});
  segmentation.SetCommand(command);
  nlohmann::json seg_statuses = nlohmann::json::object();
  for (const SegCondition c :
       {SegCondition::kAlone, SegCondition::kDistractors, SegCondition::kSimilar}) {
    const std::vector<SegSample>& samples = seg[c];
    std::vector<double> iou, times;
    int ok = 0, poor = 0;
    std::map<std::string, int> statuses;
    for (const SegSample& s : samples) {
      iou.push_back(s.iou);
      times.push_back(s.time_ms);
      ok += s.ok;
      poor += s.iou < 0.5;
      ++statuses[s.status];
    }
    seg_statuses[ToString(c)] = statuses;
    const double n = static_cast<double>(samples.size());
    segmentation.AddRow({std::string(ToString(c)), static_cast<std::int64_t>(samples.size()),
                         100.0 * ok / n, Mean(iou), Percentile(iou, 50), Percentile(iou, 0),
                         100.0 * poor / n, Percentile(times, 50)});
  }
  segmentation.AddNote(
      "Per object: demo frame with the object alone at its benchmark pose (the demo mask is the "
      "rendered one); " +
      std::to_string(seg_trials) +
      " live trial(s) with the object slid 3-15 cm and turned up to +-60 deg, each segmented "
      "alone, with 2 other benchmark objects on the table, and with those plus a similar-looking "
      "one (the same shape with another print of the same kind). Distractors stand >= 20 cm "
      "from the object and from each other.");
  segmentation.AddNote(
      "A failed segmentation counts as IoU 0 in every column; 'IoU < 0.5' is the rate of failed "
      "or wrong-object results.");
  const std::string cpu = CpuModel();
  const std::string load_after = LoadAverage();
  char machine[512];
  std::snprintf(machine, sizeof(machine),
                "Machine: %s; load average before/after: %s / %s; run time %.0f s.",
                cpu.empty() ? "unknown CPU" : cpu.c_str(), load_before.c_str(), load_after.c_str(),
                elapsed_s);
  for (BenchTable* t : {&accuracy, &timing, &segmentation}) {
    t->AddNote(machine);
    t->SetMeta("seed", args.seed);
    t->SetMeta("objects", num_objects);
    t->SetMeta("images_per_viewpoint", num_images);
    t->SetMeta("cpu", cpu);
    t->SetMeta("load_average_before", load_before);
    t->SetMeta("load_average_after", load_after);
    t->SetMeta("run_time_s", elapsed_s);
  }
  nlohmann::json views_json = nlohmann::json::array();
  for (std::size_t v = 0; v < viewpoints.size(); ++v) {
    views_json.push_back(
        {{"name", viewpoints[v].name},
         {"translation_m", viewpoints[v].translation_m},
         {"yaw_deg", viewpoints[v].yaw_rad / kDegToRad},
         {"close_region", viewpoints[v].close_region},
         {"mean_visible_fraction_of_bottleneck_mask",
          visible_count_by_view[v] > 0 ? visible_fraction_by_view[v] / visible_count_by_view[v]
                                       : NAN}});
  }
  // Per viewpoint and method, over the objects: where the failures and errors come from.
  for (std::size_t v = 0; v < viewpoints.size(); ++v) {
    nlohmann::json by_method = nlohmann::json::array();
    for (std::size_t m = 0; m < methods.size(); ++m) {
      std::vector<std::vector<std::vector<Sample>>> only_v(num_objects,
                                                           std::vector<std::vector<Sample>>(1));
      std::vector<Viewpoint> one = {viewpoints[v]};
      for (int obj = 0; obj < num_objects; ++obj) only_v[obj][0] = grid[m][obj][v];
      const MethodSummary s = Summarise(only_v, one);
      by_method.push_back({{"method", methods[m].label},
                           {"ransac_and_weights", methods[m].ransac_and_weights},
                           {"fail_percent", s.fail_percent},
                           {"translation_me_cm", s.t_me},
                           {"rotation_me_deg", s.r_me},
                           {"median_matches", s.median_matches}});
    }
    views_json[v]["methods"] = by_method;
  }
  accuracy.SetMeta("viewpoints", views_json);
  accuracy.SetMeta("per_object", per_object);
  accuracy.SetMeta("unreachable", unreachable);
  accuracy.SetMeta("skipped", skipped);
  segmentation.SetMeta("statuses", seg_statuses);
  segmentation.SetMeta("trials_per_object", seg_trials);

  for (const BenchTable* t : {&accuracy, &timing, &segmentation}) {
    std::fputs(t->ToMarkdown().c_str(), stdout);
    std::fputs("\n", stdout);
  }
  if (out) {
    WriteBenchResults({accuracy, timing, segmentation}, *out);
    WriteConfigYaml(*out, effective);
    out->Commit();
    std::printf("wrote %s\n", out->target().c_str());
  }
}

}  // namespace

void RegisterBenchMatchers(CLI::App& bench) {
  auto args = std::make_shared<BenchMatchersArgs>();
  CLI::App* cmd = bench.add_subcommand(
      "matchers",
      "Paper Table I on rendered data: stage-two relative pose (SIFT/ORB/AKAZE, and XFeat + "
      "MNN / LighterGlue with --weights-dir; with and without RANSAC+weights) and live "
      "segmentation IoU");
  cmd->add_flag("--quick", args->quick,
                "2 objects, bottleneck + 10 offsets, 3 images, 1 segmentation trial (~1 min)");
  cmd->add_option("--objects", args->objects,
                  "Number of objects (default 12; more cycle the assets with new prints)")
      ->check(CLI::Range(1, 120));
  cmd->add_option("--images", args->images,
                  "Noisy images per viewpoint (default 10, paper 50; >= 2 for the CV)")
      ->check(CLI::Range(2, 200));
  cmd->add_option("--segmentation-trials", args->segmentation_trials,
                  "Live segmentation trials per object and scene (default 3)")
      ->check(CLI::Range(1, 100));
  cmd->add_option("--seed", args->seed, "Seed of sensor noise and segmentation poses")
      ->capture_default_str()
      ->check(SeedCheck());
  cmd->add_option("--out", args->out, "Write results.md and results.json into this folder");
  cmd->add_flag("--force", args->force, "Replace a non-empty --out folder");
  cmd->add_option("--weights-dir", args->weights_dir,
                  std::string("Add the XFeat+MNN and XFeat+LighterGlue rows, with ") +
                      perception::kXFeatBackboneFile + " and " + perception::kLighterGlueFile +
                      " from this folder (without it, those rows are omitted)");
  AddConfigOption(*cmd, &args->config)
      ->description(
          "YAML configuration (docs/config.md): servo.wrist is every row's starting "
          "point (each row sets its detector, matcher and RANSAC), servo.segmenter "
          "the segmentation table's, world the rendered scenes'; written to "
          "OUT/config.yaml");
  cmd->add_flag("--quiet", args->quiet, "No progress lines (the tables are still printed)");
  cmd->add_flag("--verbose", args->verbose, "Also a line per object's segmentation trials");
  cmd->add_flag("--plain", args->plain,
                "The benchmark objects and their other-print look-alikes in one colour, no print "
                "(world.plain_task_objects, issue 21)");
  cmd->callback([args] { Run(*args); });
}

}  // namespace odil::app
