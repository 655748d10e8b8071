#include "odil/perception/global_registration.h"

#include <open3d/geometry/KDTreeFlann.h>
#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/ColoredICP.h>
#include <open3d/pipelines/registration/CorrespondenceChecker.h>
#include <open3d/pipelines/registration/FastGlobalRegistration.h>
#include <open3d/pipelines/registration/Feature.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "odil/camera/point_cloud.h"
#include "odil/geometry/ransac.h"
#include "odil/perception/random_seed.h"
#include "open3d_convert.h"

namespace odil::perception {

namespace reg = open3d::pipelines::registration;
using O3dCloud = open3d::geometry::PointCloud;
using internal::Stopwatch;

namespace {

void Require(bool ok, const std::string& field, const std::string& what) {
  if (!ok) throw std::invalid_argument("GlobalRegistrationOptions." + field + ": " + what);
}

std::string Num(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

// Downsampled, outlier-filtered cloud with normals oriented to the camera (origin of Cg).
std::shared_ptr<O3dCloud> Preprocess(const camera::PointCloud& cloud,
                                     const GlobalRegistrationOptions& o) {
  const O3dCloud raw = internal::ToOpen3D(cloud);
  std::shared_ptr<O3dCloud> down = raw.VoxelDownSample(o.voxel_m);
  if (o.outlier_neighbors > 0 && down->points_.size() > static_cast<std::size_t>(o.min_points)) {
    down = std::get<0>(down->RemoveStatisticalOutliers(
        static_cast<std::size_t>(o.outlier_neighbors), o.outlier_std_ratio));
  }
  if (!down->points_.empty()) {
    down->EstimateNormals(open3d::geometry::KDTreeSearchParamHybrid(o.normal_radius_m, 30));
    down->OrientNormalsTowardsCameraLocation(Eigen::Vector3d::Zero());
  }
  return down;
}

// `cloud` thinned to coarse_voxel_m, with the averaged normals made unit again (FPFH's angles
// assume unit normals).
std::shared_ptr<O3dCloud> Thin(const O3dCloud& cloud, const GlobalRegistrationOptions& o) {
  std::shared_ptr<O3dCloud> thin = cloud.VoxelDownSample(o.coarse_voxel_m);
  if (thin->HasNormals()) thin->NormalizeNormals();
  return thin;
}

std::shared_ptr<reg::Feature> Fpfh(const O3dCloud& cloud, const GlobalRegistrationOptions& o) {
  std::shared_ptr<reg::Feature> fpfh = reg::ComputeFPFHFeature(
      cloud, open3d::geometry::KDTreeSearchParamHybrid(o.fpfh_radius_m, o.fpfh_max_neighbors));
  // A point without neighbours (or with a degenerate normal) gets a non-finite histogram; its
  // matches then feed NaNs to Open3D's RANSAC, whose Umeyama SVD aborts on an assertion in
  // Debian's build of Open3D 0.16 (seen on lift_rack). A zero histogram matches nothing well.
  fpfh->data_ = fpfh->data_.unaryExpr([](double v) { return std::isfinite(v) ? v : 0.0; });
  return fpfh;
}

// Mutual nearest neighbours between two FPFH sets (columns are features): (demo index, live
// index) pairs.
std::vector<std::pair<int, int>> MutualFeatureMatches(const reg::Feature& a,
                                                      const reg::Feature& b) {
  std::vector<std::pair<int, int>> pairs;
  if (a.Num() == 0 || b.Num() == 0) return pairs;
  const open3d::geometry::KDTreeFlann tree_a(a), tree_b(b);
  std::vector<int> index(1);
  std::vector<double> distance2(1);
  std::vector<int> b_to_a(static_cast<std::size_t>(b.Num()), -1);
  for (int j = 0; j < static_cast<int>(b.Num()); ++j) {
    if (tree_a.SearchKNN(Eigen::VectorXd(b.data_.col(j)), 1, index, distance2) > 0) {
      b_to_a[static_cast<std::size_t>(j)] = index[0];
    }
  }
  for (int i = 0; i < static_cast<int>(a.Num()); ++i) {
    if (tree_b.SearchKNN(Eigen::VectorXd(a.data_.col(i)), 1, index, distance2) > 0 &&
        b_to_a[static_cast<std::size_t>(index[0])] == i) {
      pairs.emplace_back(i, index[0]);
    }
  }
  return pairs;
}

// Mean over the RGB channels of the normalised cross-correlation of corresponding colours: 1
// when the textures line up (whatever the lighting gain and offset), ~0 for unrelated ones.
double ColorNcc(const O3dCloud& source, const O3dCloud& target, const reg::CorrespondenceSet& c) {
  if (!source.HasColors() || !target.HasColors() || c.size() < 3) return 0.0;
  double ncc_sum = 0.0;
  int channels = 0;
  for (int ch = 0; ch < 3; ++ch) {
    double ms = 0.0, mt = 0.0;
    for (const Eigen::Vector2i& p : c) {
      ms += source.colors_[static_cast<std::size_t>(p[0])][ch];
      mt += target.colors_[static_cast<std::size_t>(p[1])][ch];
    }
    ms /= static_cast<double>(c.size());
    mt /= static_cast<double>(c.size());
    double sst = 0.0, sss = 0.0, stt = 0.0;
    for (const Eigen::Vector2i& p : c) {
      const double a = source.colors_[static_cast<std::size_t>(p[0])][ch] - ms;
      const double b = target.colors_[static_cast<std::size_t>(p[1])][ch] - mt;
      sst += a * b;
      sss += a * a;
      stt += b * b;
    }
    // A channel flat in either cloud (below ~1/255 RMS) carries no texture to compare.
    constexpr double kMinVariance = 1.5e-5;
    const double n = static_cast<double>(c.size());
    if (sss / n < kMinVariance || stt / n < kMinVariance) continue;
    ncc_sum += sst / std::sqrt(sss * stt);
    ++channels;
  }
  return channels > 0 ? ncc_sum / channels : 0.0;
}

Eigen::Vector3d Centroid(const O3dCloud& cloud) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : cloud.points_) c += p;
  return cloud.points_.empty() ? c : Eigen::Vector3d(c / static_cast<double>(cloud.points_.size()));
}

// A point on the vertical axis (along `up`) through the centre of the cloud's footprint: the
// midpoint of its robust extent along the principal axes of its projection on the table. For a
// box seen from above this is the box's own vertical axis (the top face spans the footprint),
// about which its half-turn is a symmetry; the centroid of a partial view is not (it leans
// towards the visible side faces by ~1-2 cm, too far for ICP to recover after a turn).
// The footprint of a cloud seen along `up`: the centre of its 2-98 % box in the principal axes
// of the points projected on the plane normal to up, the major axis and its extent.
struct Footprint {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d major_axis = Eigen::Vector3d::UnitX();
  double major_extent_m = 0.0;
};

Footprint MeasureFootprint(const O3dCloud& cloud, const Eigen::Vector3d& up) {
  const Eigen::Vector3d helper =
      std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d e1 = up.cross(helper).normalized();
  const Eigen::Vector3d e2 = up.cross(e1);
  const Eigen::Vector3d centroid = Centroid(cloud);
  const std::size_t n = cloud.points_.size();
  std::vector<Eigen::Vector2d> q;
  q.reserve(n);
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const Eigen::Vector3d& p : cloud.points_) {
    const Eigen::Vector3d d = p - centroid;
    q.emplace_back(e1.dot(d), e2.dot(d));
    cov += q.back() * q.back().transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  Footprint f;
  Eigen::Vector2d centre2 = Eigen::Vector2d::Zero();
  for (int axis = 0; axis < 2; ++axis) {
    const Eigen::Vector2d a = eig.eigenvectors().col(axis);
    std::vector<double> proj;
    proj.reserve(n);
    for (const Eigen::Vector2d& x : q) proj.push_back(a.dot(x));
    // 2 % of the points at either end may be fringe or noise.
    const std::size_t lo = n / 50, hi = n - 1 - n / 50;
    std::nth_element(proj.begin(), proj.begin() + static_cast<std::ptrdiff_t>(lo), proj.end());
    const double p_lo = proj[lo];
    std::nth_element(proj.begin(), proj.begin() + static_cast<std::ptrdiff_t>(hi), proj.end());
    const double p_hi = proj[hi];
    centre2 += a * 0.5 * (p_lo + p_hi);
    if (axis == 1) {  // Eigenvalues ascend: column 1 is the major axis.
      f.major_axis = (a.x() * e1 + a.y() * e2).normalized();
      f.major_extent_m = p_hi - p_lo;
    }
  }
  f.centre = centroid + centre2.x() * e1 + centre2.y() * e2;
  return f;
}

// Where the sweeps put the demo footprint's centre in the live one: its centre and, when the
// live footprint is longer than the demo's by more than 2 slide_min_m (the mask holds the
// object and something touching it, e.g. split_blocks' joined pair seen as one cluster), also
// the two ends of the range the object's centre can have along the major axis. From the centre
// alone ICP slid onto whichever part was nearer.
std::vector<Eigen::Vector3d> SweepPivots(const Footprint& live, double demo_major_extent_m,
                                         const GlobalRegistrationOptions& o) {
  std::vector<Eigen::Vector3d> pivots{live.centre};
  const double excess_m = live.major_extent_m - demo_major_extent_m;
  if (o.slide_hypotheses && excess_m > 2.0 * o.slide_min_m) {
    pivots.push_back(live.centre + 0.5 * excess_m * live.major_axis);
    pivots.push_back(live.centre - 0.5 * excess_m * live.major_axis);
  }
  return pivots;
}

// Normals (Cg, towards the camera) of the planes the live object may rest on other than the
// table: up to support_planes dominant planes of the live pixels in a ring of support_ring_px
// around the mask, each fitted on what the previous left, kept when they hold
// support_min_points points and are tilted by support_min_tilt_rad..support_max_tilt_rad from
// `up` (the table normal).
std::vector<Eigen::Vector3d> SupportNormals(const camera::RgbdFrame& live, const cv::Mat& mask,
                                            const Eigen::Vector3d& up,
                                            const GlobalRegistrationOptions& o) {
  std::vector<Eigen::Vector3d> normals;
  if (o.support_yaw_hypotheses <= 0 || o.support_planes <= 0 || o.support_ring_px <= 0) {
    return normals;
  }
  cv::Mat ring;
  const cv::Mat kernel = cv::getStructuringElement(
      cv::MORPH_ELLIPSE, cv::Size(2 * o.support_ring_px + 1, 2 * o.support_ring_px + 1));
  cv::dilate(mask, ring, kernel);
  ring.setTo(0, mask);
  const camera::PointCloud cloud =
      camera::DepthToPointCloud(live, ring, o.stride_px, o.min_depth_m, o.max_depth_m);
  std::vector<Eigen::Vector3d> points = cloud.points;
  internal::PlaneFitParams params;  // The table's band and iterations (ClusterSegmenter's).
  for (int k = 0; k < o.support_planes; ++k) {
    if (points.size() < static_cast<std::size_t>(o.support_min_points)) break;
    const auto fit = internal::FitDominantPlane(points, params);
    if (!fit) break;
    const internal::Plane& plane = fit->first;
    std::vector<Eigen::Vector3d> rest;
    rest.reserve(points.size());
    for (const Eigen::Vector3d& p : points) {
      if (std::abs(plane.Height(p)) > params.distance_m) rest.push_back(p);
    }
    if (points.size() - rest.size() < static_cast<std::size_t>(o.support_min_points)) break;
    const double tilt = std::acos(std::clamp(plane.normal.dot(up), -1.0, 1.0));
    if (tilt >= o.support_min_tilt_rad && tilt <= o.support_max_tilt_rad) {
      normals.push_back(plane.normal);
    }
    points = std::move(rest);
  }
  return normals;
}

}  // namespace

struct GlobalRegistration::Impl {
  GlobalRegistrationOptions options;
  std::shared_ptr<O3dCloud> demo;
  std::shared_ptr<O3dCloud> demo_coarse;  // demo thinned to coarse_voxel_m: features, coarse ICP.
  std::shared_ptr<reg::Feature> demo_fpfh;
  Eigen::Vector3d up_Cg = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d demo_pivot = Eigen::Vector3d::Zero();  // Demo footprint centre (Cg).
  double demo_major_extent_m = 0.0;                      // Along its footprint's major axis.
  bool demo_textured = false;
  int width = 0;
  int height = 0;
};

void GlobalRegistrationOptions::Validate() const {
  Require(stride_px >= 1, "stride_px", "must be >= 1, got " + Num(stride_px));
  Require(min_depth_m >= 0.0 && min_depth_m < max_depth_m, "min_depth_m",
          "need 0 <= min_depth_m < max_depth_m, got " + Num(min_depth_m) + ", " + Num(max_depth_m));
  Require(voxel_m > 0.0, "voxel_m", "must be > 0, got " + Num(voxel_m));
  Require(outlier_neighbors >= 0, "outlier_neighbors",
          "must be >= 0, got " + Num(outlier_neighbors));
  Require(outlier_std_ratio > 0.0, "outlier_std_ratio",
          "must be > 0, got " + Num(outlier_std_ratio));
  Require(min_points >= 3, "min_points", "must be >= 3, got " + Num(min_points));
  Require(normal_radius_m > 0.0, "normal_radius_m", "must be > 0, got " + Num(normal_radius_m));
  Require(fpfh_radius_m > 0.0, "fpfh_radius_m", "must be > 0, got " + Num(fpfh_radius_m));
  Require(fpfh_max_neighbors >= 3, "fpfh_max_neighbors",
          "must be >= 3, got " + Num(fpfh_max_neighbors));
  Require(use_fgr || use_ransac, "use_fgr", "at least one of use_fgr, use_ransac must be true");
  Require(fgr_max_correspondence_m > 0.0, "fgr_max_correspondence_m",
          "must be > 0, got " + Num(fgr_max_correspondence_m));
  Require(fgr_iterations >= 1, "fgr_iterations", "must be >= 1, got " + Num(fgr_iterations));
  Require(ransac_max_correspondence_m > 0.0, "ransac_max_correspondence_m",
          "must be > 0, got " + Num(ransac_max_correspondence_m));
  Require(ransac_max_iterations >= 1, "ransac_max_iterations",
          "must be >= 1, got " + Num(ransac_max_iterations));
  Require(ransac_confidence > 0.0 && ransac_confidence <= 1.0, "ransac_confidence",
          "must be in (0, 1], got " + Num(ransac_confidence));
  Require(ransac_edge_similarity > 0.0 && ransac_edge_similarity < 1.0, "ransac_edge_similarity",
          "must be in (0, 1), got " + Num(ransac_edge_similarity));
  Require(yaw_hypotheses >= 1, "yaw_hypotheses", "must be >= 1, got " + Num(yaw_hypotheses));
  Require(table_yaw_hypotheses >= 0, "table_yaw_hypotheses",
          "must be >= 0, got " + Num(table_yaw_hypotheses));
  Require(support_yaw_hypotheses >= 0, "support_yaw_hypotheses",
          "must be >= 0, got " + Num(support_yaw_hypotheses));
  Require(std::isfinite(slide_min_m) && slide_min_m >= 0.0, "slide_min_m",
          "must be finite and >= 0 (m), got " + Num(slide_min_m));
  Require(support_ring_px >= 1, "support_ring_px", "must be >= 1, got " + Num(support_ring_px));
  Require(support_planes >= 0, "support_planes", "must be >= 0, got " + Num(support_planes));
  Require(support_min_points >= 3, "support_min_points",
          "must be >= 3, got " + Num(support_min_points));
  Require(support_min_tilt_rad >= 0.0 && support_min_tilt_rad <= support_max_tilt_rad &&
              support_max_tilt_rad < M_PI / 2,
          "support_min_tilt_rad",
          "need 0 <= support_min_tilt_rad <= support_max_tilt_rad < π/2, got " +
              Num(support_min_tilt_rad) + ", " + Num(support_max_tilt_rad));
  Require(icp_runaway_fitness_drop >= 0.0 && icp_runaway_fitness_drop <= 1.0,
          "icp_runaway_fitness_drop", "must be in [0, 1], got " + Num(icp_runaway_fitness_drop));
  Require(icp_fine_correspondence_m > 0.0, "icp_fine_correspondence_m",
          "must be > 0, got " + Num(icp_fine_correspondence_m));
  Require(icp_coarse_correspondence_m >= icp_fine_correspondence_m, "icp_coarse_correspondence_m",
          "must be >= icp_fine_correspondence_m, got " + Num(icp_coarse_correspondence_m));
  Require(coarse_voxel_m >= voxel_m, "coarse_voxel_m",
          "must be >= voxel_m, got " + Num(coarse_voxel_m));
  Require(icp_relative_tolerance > 0.0, "icp_relative_tolerance",
          "must be > 0, got " + Num(icp_relative_tolerance));
  Require(icp_refine_max_iterations >= 1, "icp_refine_max_iterations",
          "must be >= 1, got " + Num(icp_refine_max_iterations));
  Require(refine_score_window >= 0.0, "refine_score_window",
          "must be >= 0, got " + Num(refine_score_window));
  Require(max_refined_hypotheses >= 1, "max_refined_hypotheses",
          "must be >= 1, got " + Num(max_refined_hypotheses));
  Require(colored_icp_lambda_geometric >= 0.0 && colored_icp_lambda_geometric <= 1.0,
          "colored_icp_lambda_geometric",
          "must be in [0, 1], got " + Num(colored_icp_lambda_geometric));
  Require(icp_coarse_max_iterations >= 1, "icp_coarse_max_iterations",
          "must be >= 1, got " + Num(icp_coarse_max_iterations));
  Require(icp_max_iterations >= 1, "icp_max_iterations",
          "must be >= 1, got " + Num(icp_max_iterations));
  Require(duplicate_translation_m > 0.0, "duplicate_translation_m",
          "must be > 0, got " + Num(duplicate_translation_m));
  Require(duplicate_rotation_rad > 0.0, "duplicate_rotation_rad",
          "must be > 0, got " + Num(duplicate_rotation_rad));
  Require(color_weight >= 0.0, "color_weight", "must be >= 0, got " + Num(color_weight));
  Require(candidate_color_weight >= 0.0, "candidate_color_weight",
          "must be >= 0, got " + Num(candidate_color_weight));
  Require(score_tie >= 0.0, "score_tie", "must be >= 0, got " + Num(score_tie));
  Require(min_fitness >= 0.0 && min_fitness <= 1.0, "min_fitness",
          "must be in [0, 1], got " + Num(min_fitness));
  Require(depth_agreement_m > 0.0 && std::isfinite(depth_agreement_m), "depth_agreement_m",
          "must be > 0, got " + Num(depth_agreement_m));
  Require(min_depth_agreement >= 0.0 && min_depth_agreement <= 1.0, "min_depth_agreement",
          "must be in [0, 1], got " + Num(min_depth_agreement));
  Require(min_visible_fraction >= 0.0 && min_visible_fraction <= 1.0, "min_visible_fraction",
          "must be in [0, 1], got " + Num(min_visible_fraction));
  Require(min_fitness_occluded >= 0.0 && min_fitness_occluded <= 1.0, "min_fitness_occluded",
          "must be in [0, 1], got " + Num(min_fitness_occluded));
  Require(max_inlier_rmse_m > 0.0, "max_inlier_rmse_m",
          "must be > 0, got " + Num(max_inlier_rmse_m));
  Require(min_color_ncc >= -1.0 && min_color_ncc <= 1.0, "min_color_ncc",
          "must be in [-1, 1], got " + Num(min_color_ncc));
  Require(distinct_rotation_rad > 0.0 && distinct_rotation_rad <= M_PI, "distinct_rotation_rad",
          "must be in (0, π], got " + Num(distinct_rotation_rad));
}

const char* ToString(RegistrationStatus status) {
  switch (status) {
    case RegistrationStatus::kOk:
      return "ok";
    case RegistrationStatus::kInvalidInput:
      return "invalid input";
    case RegistrationStatus::kEmptyMask:
      return "empty mask";
    case RegistrationStatus::kTooFewPoints:
      return "too few points";
    case RegistrationStatus::kLowFitness:
      return "low fitness";
    case RegistrationStatus::kHighRmse:
      return "high rmse";
    case RegistrationStatus::kColorMismatch:
      return "colour mismatch";
  }
  return "unknown";
}

const char* ToString(HypothesisSource source) {
  switch (source) {
    case HypothesisSource::kFgr:
      return "fgr";
    case HypothesisSource::kRansac:
      return "ransac";
    case HypothesisSource::kTableSweep:
      return "table_sweep";
    case HypothesisSource::kSupportSweep:
      return "support_sweep";
  }
  return "unknown";
}

GlobalRegistration::GlobalRegistration(const camera::RgbdFrame& demo, const cv::Mat& demo_mask,
                                       GlobalRegistrationOptions options)
    : impl_(std::make_unique<Impl>()) {
  UseOneLibraryThread();  // Deterministic sums (random_seed.h).
  options.Validate();
  impl_->options = std::move(options);
  const GlobalRegistrationOptions& o = impl_->options;
  std::string why;
  if (!camera::ValidateFrame(demo, &why)) {
    throw std::invalid_argument("GlobalRegistration: demo frame: " + why);
  }
  if (!camera::ValidateMask(demo_mask, demo.intrinsics, &why)) {
    throw std::invalid_argument("GlobalRegistration: demo mask: " + why);
  }
  impl_->width = demo.intrinsics.width;
  impl_->height = demo.intrinsics.height;
  const camera::PointCloud object =
      camera::DepthToPointCloud(demo, demo_mask, o.stride_px, o.min_depth_m, o.max_depth_m);
  impl_->demo = Preprocess(object, o);
  if (impl_->demo->points_.size() < static_cast<std::size_t>(o.min_points)) {
    throw std::invalid_argument(
        "GlobalRegistration: the demo mask selects " + std::to_string(impl_->demo->points_.size()) +
        " points after downsampling, fewer than min_points " + std::to_string(o.min_points));
  }
  impl_->demo_coarse = Thin(*impl_->demo, o);
  impl_->demo_fpfh = Fpfh(*impl_->demo_coarse, o);

  // The yaw axis: the table normal from the whole demo frame (the global camera does not move
  // between demo and test). A coarse lift is plenty for one plane.
  constexpr int kPlaneStridePx = 6;
  constexpr double kMinTableFraction = 0.2;  // As ClusterSegmenterOptions's default.
  const camera::PointCloud scene =
      camera::DepthToPointCloud(demo, cv::Mat(), kPlaneStridePx, o.min_depth_m, o.max_depth_m);
  const auto plane = internal::FitDominantPlane(scene.points, internal::PlaneFitParams{});
  if (plane && plane->second >= kMinTableFraction) {
    impl_->up_Cg = plane->first.normal;
  } else {
    // No table: the demo cloud's direction of least spread, towards the camera.
    const Eigen::Vector3d c = Centroid(*impl_->demo);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const Eigen::Vector3d& p : impl_->demo->points_) cov += (p - c) * (p - c).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    Eigen::Vector3d n = eig.eigenvectors().col(0);
    if (n.dot(-c) < 0.0) n = -n;
    impl_->up_Cg = n.normalized();
  }
  const Footprint demo_footprint = MeasureFootprint(*impl_->demo, impl_->up_Cg);
  impl_->demo_pivot = demo_footprint.centre;
  impl_->demo_major_extent_m = demo_footprint.major_extent_m;

  // Textured: some colour channel varies by more than 2 % of full scale (5/255) over the object;
  // below that the colour NCC is noise.
  constexpr double kTexturedStd = 0.02;
  if (impl_->demo->HasColors()) {
    const std::size_t n = impl_->demo->colors_.size();
    Eigen::Vector3d mean = Eigen::Vector3d::Zero(), sq = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& c : impl_->demo->colors_) {
      mean += c;
      sq += c.cwiseProduct(c);
    }
    mean /= static_cast<double>(n);
    const Eigen::Vector3d var = sq / static_cast<double>(n) - mean.cwiseProduct(mean);
    impl_->demo_textured = var.maxCoeff() > kTexturedStd * kTexturedStd;
  }
}

GlobalRegistration::~GlobalRegistration() = default;
GlobalRegistration::GlobalRegistration(GlobalRegistration&&) noexcept = default;
GlobalRegistration& GlobalRegistration::operator=(GlobalRegistration&&) noexcept = default;

const GlobalRegistrationOptions& GlobalRegistration::options() const { return impl_->options; }
int GlobalRegistration::demo_points() const {
  return static_cast<int>(impl_->demo->points_.size());
}
Eigen::Vector3d GlobalRegistration::up_Cg() const { return impl_->up_Cg; }
bool GlobalRegistration::demo_textured() const { return impl_->demo_textured; }

namespace {

struct DepthComparison {
  double agreement = 0.0;         // agree / (agree + conflict).
  double visible_fraction = 0.0;  // (agree + conflict) / demo points.
};

// Render and compare: the demo points moved by dX_CgO into the live view, projected into the
// live depth image (the same camera), each against the depth there. Agree: within
// tolerance_m. Conflict: the live surface is farther (the camera sees through where the
// object should be). Hidden (nearer live surface), off the image, behind the camera or
// without live depth: not compared.
DepthComparison CompareWithLiveDepth(const O3dCloud& demo_Cg, const geometry::Pose& dX_CgO,
                                     const camera::RgbdFrame& live, double tolerance_m) {
  const camera::Intrinsics& K = live.intrinsics;
  const Eigen::Matrix3d R = dX_CgO.rotation_matrix();
  const Eigen::Vector3d t = dX_CgO.translation();
  int agree = 0, conflict = 0;
  for (const Eigen::Vector3d& p_demo : demo_Cg.points_) {
    const Eigen::Vector3d p = R * p_demo + t;
    if (p.z() <= 1e-6) continue;
    const int u = static_cast<int>(std::lround(K.fx * p.x() / p.z() + K.cx));
    const int v = static_cast<int>(std::lround(K.fy * p.y() / p.z() + K.cy));
    if (u < 0 || v < 0 || u >= K.width || v >= K.height) continue;
    const float z_live = live.depth_m.at<float>(v, u);
    if (!(z_live > 0.0f)) continue;
    const double dz = static_cast<double>(z_live) - p.z();
    if (dz > tolerance_m) {
      ++conflict;
    } else if (dz >= -tolerance_m) {
      ++agree;
    }
  }
  DepthComparison c;
  const int compared = agree + conflict;
  if (compared > 0) c.agreement = static_cast<double>(agree) / compared;
  if (!demo_Cg.points_.empty()) {
    c.visible_fraction = static_cast<double>(compared) / static_cast<double>(demo_Cg.points_.size());
  }
  return c;
}

}  // namespace

RegistrationResult GlobalRegistration::Register(const camera::RgbdFrame& live,
                                                const cv::Mat& live_mask) const {
  UseOneLibraryThread();  // Deterministic sums (random_seed.h).
  Stopwatch total;
  const GlobalRegistrationOptions& o = impl_->options;
  RegistrationResult r;
  r.demo_points = demo_points();
  std::string why;
  if (!camera::ValidateFrame(live, &why)) {
    r.message = "live frame: " + why;
    return r;
  }
  if (live.intrinsics.width != impl_->width || live.intrinsics.height != impl_->height) {
    r.message = "live frame is " + std::to_string(live.intrinsics.width) + "x" +
                std::to_string(live.intrinsics.height) + " but the demo frame was " +
                std::to_string(impl_->width) + "x" + std::to_string(impl_->height) +
                " (stage 1 registers two images of the same global camera)";
    return r;
  }
  if (!camera::ValidateMask(live_mask, live.intrinsics, &why)) {
    r.message = "live mask: " + why;
    return r;
  }
  if (cv::countNonZero(live_mask) == 0) {
    r.status = RegistrationStatus::kEmptyMask;
    r.message = "the live mask selects no pixel";
    return r;
  }

  Stopwatch pre;
  const camera::PointCloud object =
      camera::DepthToPointCloud(live, live_mask, o.stride_px, o.min_depth_m, o.max_depth_m);
  const std::shared_ptr<O3dCloud> target = Preprocess(object, o);
  r.live_points = static_cast<int>(target->points_.size());
  r.timings.preprocess_ms = pre.ElapsedMs();
  if (r.live_points < o.min_points) {
    r.status = RegistrationStatus::kTooFewPoints;
    r.message = "the live object cloud has " + std::to_string(r.live_points) +
                " points after downsampling, fewer than min_points " + std::to_string(o.min_points);
    r.timings.total_ms = total.ElapsedMs();
    return r;
  }
  Stopwatch feat;
  const std::shared_ptr<O3dCloud> target_coarse = Thin(*target, o);
  const std::shared_ptr<reg::Feature> target_fpfh = Fpfh(*target_coarse, o);
  r.timings.features_ms = feat.ElapsedMs();
  const O3dCloud& source = *impl_->demo;

  // Global hypotheses: the demo -> live transform from feature matches.
  std::vector<std::pair<HypothesisSource, Eigen::Matrix4d>> global;
  if (o.use_fgr) {
    Stopwatch w;
    reg::FastGlobalRegistrationOption fgr;
    fgr.use_absolute_scale_ = true;
    fgr.maximum_correspondence_distance_ = o.fgr_max_correspondence_m;
    fgr.iteration_number_ = o.fgr_iterations;
    try {
      // FGR's tuple test samples from Open3D's global engine: seeded here, the hypothesis is a
      // function of the two clouds alone (random_seed.h).
      constexpr std::uint32_t kFgrSeed = 0x46475221;  // "FGR!"
      SeedOpen3dEngine(kFgrSeed);
      const reg::RegistrationResult g = reg::FastGlobalRegistrationBasedOnFeatureMatching(
          *impl_->demo_coarse, *target_coarse, *impl_->demo_fpfh, *target_fpfh, fgr);
      global.emplace_back(HypothesisSource::kFgr, g.transformation_);
    } catch (const std::exception&) {
      // Open3D throws on degenerate input (e.g. no feature match): the other hypotheses remain.
    }
    r.timings.fgr_ms = w.ElapsedMs();
  }
  // RANSAC on FPFH correspondences with our own RansacKabsch (geometry/ransac.h), not Open3D's
  // RegistrationRANSACBasedOnFeatureMatching: Debian's Open3D 0.16 is built with assertions on
  // and aborts inside its Umeyama SVD on some inputs (seen on lift_rack), which no exception
  // handler can catch. Correspondences: mutual nearest neighbours in FPFH space.
  if (o.use_ransac) {
    Stopwatch w;
    const std::vector<std::pair<int, int>> pairs =
        MutualFeatureMatches(*impl_->demo_fpfh, *target_fpfh);
    if (pairs.size() >= 9) {
      std::vector<Eigen::Vector3d> p_demo, p_live;
      for (const auto& [i, j] : pairs) {
        p_demo.push_back(impl_->demo_coarse->points_[static_cast<std::size_t>(i)]);
        p_live.push_back(target_coarse->points_[static_cast<std::size_t>(j)]);
      }
      geometry::RansacOptions ransac;
      ransac.inlier_threshold_m = o.ransac_max_correspondence_m;
      ransac.confidence = o.ransac_confidence;
      ransac.max_iterations = o.ransac_max_iterations;
      ransac.min_inliers = 3;
      const geometry::RansacResult g =
          geometry::RansacKabsch(p_demo, p_live, std::vector<double>(pairs.size(), 1.0), ransac);
      if (g.ok()) global.emplace_back(HypothesisSource::kRansac, g.X_BA.matrix());
    }
    r.timings.ransac_ms = w.ElapsedMs();
  }

  // Initial poses: each global hypothesis turned by k·360°/yaw_hypotheses about the vertical
  // through the live footprint's centre, and the table sweep: the demo footprint's centre moved
  // onto the live one, turned by k·360°/table_yaw_hypotheses.
  Stopwatch icp;
  const Footprint live_footprint = MeasureFootprint(*target, impl_->up_Cg);
  const Eigen::Vector3d pivot = live_footprint.centre;
  // The turn by `angle` about `axis` after the rigid motion that takes `from` onto `to` with
  // `align` (a rotation).
  auto turn = [](double angle, const Eigen::Vector3d& axis, const Eigen::Matrix3d& align,
                 const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(angle, axis).toRotationMatrix() * align;
    T.translation() = to - T.linear() * from;
    return Eigen::Matrix4d(T.matrix());
  };
  const Eigen::Matrix3d I3 = Eigen::Matrix3d::Identity();
  struct Init {
    HypothesisSource source;
    int step;
    Eigen::Matrix4d T;
  };
  std::vector<Init> inits;
  for (const auto& [src, T_global] : global) {
    for (int k = 0; k < o.yaw_hypotheses; ++k) {
      inits.push_back(
          {src, k,
           turn(2.0 * M_PI * k / o.yaw_hypotheses, impl_->up_Cg, I3, pivot, pivot) * T_global});
    }
  }
  // Steps >= the sweep's count are the slid pivots (SweepPivots), k + count · pivot index.
  const std::vector<Eigen::Vector3d> table_pivots =
      SweepPivots(live_footprint, impl_->demo_major_extent_m, o);
  for (std::size_t p = 0; p < table_pivots.size(); ++p) {
    for (int k = 0; k < o.table_yaw_hypotheses; ++k) {
      inits.push_back({HypothesisSource::kTableSweep,
                       k + o.table_yaw_hypotheses * static_cast<int>(p),
                       turn(2.0 * M_PI * k / o.table_yaw_hypotheses, impl_->up_Cg, I3,
                            impl_->demo_pivot, table_pivots[p])});
    }
  }
  // The support sweep (6-DoF): the demo's table normal turned onto each support normal, the
  // footprints' centres aligned, turned about the support normal. The global hypotheses'
  // turns about it get steps yaw_hypotheses + k.
  r.support_normals_Cg = SupportNormals(live, live_mask, impl_->up_Cg, o);
  for (const Eigen::Vector3d& n : r.support_normals_Cg) {
    const Eigen::Matrix3d align =
        Eigen::Quaterniond::FromTwoVectors(impl_->up_Cg, n).toRotationMatrix();
    const Footprint support_footprint = MeasureFootprint(*target, n);
    const Eigen::Vector3d support_pivot = support_footprint.centre;
    const std::vector<Eigen::Vector3d> support_pivots =
        SweepPivots(support_footprint, impl_->demo_major_extent_m, o);
    for (std::size_t p = 0; p < support_pivots.size(); ++p) {
      for (int k = 0; k < o.support_yaw_hypotheses; ++k) {
        inits.push_back({HypothesisSource::kSupportSweep,
                         k + o.support_yaw_hypotheses * static_cast<int>(p),
                         turn(2.0 * M_PI * k / o.support_yaw_hypotheses, n, align,
                              impl_->demo_pivot, support_pivots[p])});
      }
    }
    for (const auto& [src, T_global] : global) {
      for (int k = 1; k < o.yaw_hypotheses; ++k) {
        inits.push_back(
            {src, o.yaw_hypotheses + k,
             turn(2.0 * M_PI * k / o.yaw_hypotheses, n, I3, support_pivot, support_pivot) *
                 T_global});
      }
    }
  }

  // Coarse point-to-plane ICP from each, with the demo cloud thinned to coarse_voxel_m (the live
  // one keeps every point, so the correspondences stay exact).
  const reg::TransformationEstimationPointToPlane point_to_plane;
  const reg::ICPConvergenceCriteria coarse_criteria(
      o.icp_relative_tolerance, o.icp_relative_tolerance, o.icp_coarse_max_iterations);
  const reg::ICPConvergenceCriteria refine_criteria(
      o.icp_relative_tolerance, o.icp_relative_tolerance, o.icp_refine_max_iterations);
  const reg::ICPConvergenceCriteria criteria(o.icp_relative_tolerance, o.icp_relative_tolerance,
                                             o.icp_max_iterations);
  const Eigen::Vector3d c_demo = Centroid(source);
  auto score = [&o](double fitness, double ncc) {
    return fitness + (o.select_by_color ? o.color_weight * ncc : 0.0);
  };
  struct Coarse {
    HypothesisSource source;
    int step;
    Eigen::Matrix4d T;
    double score;
  };
  std::vector<Coarse> unique;  // Distinct coarse results, in the order found.
  for (const Init& init : inits) {
    ++r.hypotheses_tried;
    reg::RegistrationResult coarse;
    try {
      // Point-to-plane ICP can run away when the overlap constrains a direction poorly (a small
      // object seen mostly through one face: insert_pencil's sharpener behind the occluder; in
      // simulation every one of 32 starts ended at fitness 0). Then the start is kept.
      const reg::RegistrationResult start = reg::EvaluateRegistration(
          *impl_->demo_coarse, *target, o.icp_coarse_correspondence_m, init.T);
      coarse = reg::RegistrationICP(*impl_->demo_coarse, *target, o.icp_coarse_correspondence_m,
                                    init.T, point_to_plane, coarse_criteria);
      if (!coarse.transformation_.allFinite() || coarse.fitness_ < start.fitness_) coarse = start;
    } catch (const std::exception&) {
      continue;  // Open3D throws when no point has a correspondence.
    }
    if (coarse.fitness_ <= 0.0) continue;  // No overlap at all: not a hypothesis.
    // Hypotheses that converged to the same pose need only one fine pass.
    const Eigen::Matrix4d& Tc = coarse.transformation_;
    bool duplicate = false;
    for (const Coarse& u : unique) {
      const Eigen::Matrix3d dR = u.T.topLeftCorner<3, 3>().transpose() * Tc.topLeftCorner<3, 3>();
      const double dt = (u.T.topLeftCorner<3, 3>() * c_demo + u.T.topRightCorner<3, 1>() -
                         Tc.topLeftCorner<3, 3>() * c_demo - Tc.topRightCorner<3, 1>())
                            .norm();
      duplicate = duplicate || (dt < o.duplicate_translation_m &&
                                Eigen::AngleAxisd(dR).angle() < o.duplicate_rotation_rad);
    }
    if (!duplicate) {
      unique.push_back({init.source, init.step, Tc,
                        score(coarse.fitness_,
                              ColorNcc(*impl_->demo_coarse, *target, coarse.correspondence_set_))});
    }
  }
  // Refinement on the full demo cloud of the best coarse results: those within
  // refine_score_window of the best coarse score, at most max_refined_hypotheses of them.
  std::stable_sort(unique.begin(), unique.end(),
                   [](const Coarse& a, const Coarse& b) { return a.score > b.score; });
  std::size_t keep = 0;
  while (keep < unique.size() && keep < static_cast<std::size_t>(o.max_refined_hypotheses) &&
         unique[keep].score >= unique.front().score - o.refine_score_window) {
    ++keep;
  }
  unique.resize(keep);
  std::vector<Eigen::Matrix4d> refined_T;
  for (const Coarse& u : unique) {
    reg::RegistrationResult fine;
    // No run-away guard here (icp_runaway_fitness_drop): the coloured ICP may lower the
    // geometric fitness to align the texture, and the polish below catches a drift of the winner.
    try {
      fine = o.colored_icp
                 ? reg::RegistrationColoredICP(
                       source, *target, o.icp_fine_correspondence_m, u.T,
                       reg::TransformationEstimationForColoredICP(o.colored_icp_lambda_geometric),
                       refine_criteria)
                 : reg::RegistrationICP(source, *target, o.icp_fine_correspondence_m, u.T,
                                        point_to_plane, refine_criteria);
    } catch (const std::exception&) {
      // Open3D's coloured ICP throws when no point has a correspondence: a poor pose, kept
      // (unrefined) so that its low fitness is reported.
      fine = reg::EvaluateRegistration(source, *target, o.icp_fine_correspondence_m, u.T);
    }
    if (!fine.transformation_.allFinite()) continue;
    RegistrationHypothesis h;
    h.source = u.source;
    h.yaw_step = u.step;
    h.dX_CgO = geometry::Pose::FromMatrix(fine.transformation_, 1e-4, "ICP transformation");
    h.fitness = fine.fitness_;
    h.inlier_rmse_m = fine.inlier_rmse_;
    h.color_ncc = ColorNcc(source, *target, fine.correspondence_set_);
    h.selection_score = score(h.fitness, h.color_ncc);
    h.coarse_score = u.score;
    r.hypotheses.push_back(h);
    refined_T.push_back(fine.transformation_);
  }
  if (r.hypotheses.empty()) {
    r.status = RegistrationStatus::kLowFitness;
    r.message = "no hypothesis survived (degenerate clouds)";
    r.timings.icp_ms = icp.ElapsedMs();
    r.timings.total_ms = total.ElapsedMs();
    return r;
  }

  // Selection: the best score (fitness + color_weight · NCC); scores within score_tie of it
  // are tied and go to the lowest RMSE. The rival is the best-scoring distinct pose.
  double best_score = -std::numeric_limits<double>::infinity();
  for (const RegistrationHypothesis& h : r.hypotheses) {
    best_score = std::max(best_score, h.selection_score);
  }
  for (int i = 0; i < static_cast<int>(r.hypotheses.size()); ++i) {
    const RegistrationHypothesis& h = r.hypotheses[static_cast<std::size_t>(i)];
    if (h.selection_score < best_score - o.score_tie) continue;
    if (r.best_hypothesis < 0 ||
        h.inlier_rmse_m < r.hypotheses[static_cast<std::size_t>(r.best_hypothesis)].inlier_rmse_m) {
      r.best_hypothesis = i;
    }
  }
  const RegistrationHypothesis& best = r.hypotheses[static_cast<std::size_t>(r.best_hypothesis)];
  for (int i = 0; i < static_cast<int>(r.hypotheses.size()); ++i) {
    const RegistrationHypothesis& h = r.hypotheses[static_cast<std::size_t>(i)];
    if (geometry::RotationDistance(h.dX_CgO, best.dX_CgO) <= o.distinct_rotation_rad) continue;
    if (r.rival_hypothesis < 0 ||
        h.selection_score >
            r.hypotheses[static_cast<std::size_t>(r.rival_hypothesis)].selection_score) {
      r.rival_hypothesis = i;
    }
  }
  // Polish: point-to-plane from the winner of the coloured ICP, whose photometric term biases
  // the optimum by a few mm (voxel-averaged colours differ between the two views).
  if (o.colored_icp) {
    RegistrationHypothesis& w = r.hypotheses[static_cast<std::size_t>(r.best_hypothesis)];
    reg::RegistrationResult polish;
    try {
      polish = reg::RegistrationICP(source, *target, o.icp_fine_correspondence_m,
                                    refined_T[static_cast<std::size_t>(r.best_hypothesis)],
                                    point_to_plane, criteria);
    } catch (const std::exception&) {
      polish.correspondence_set_.clear();  // Keep the coloured ICP's result.
    }
    // Kept unless it ran away (fitness dropped by more than noise).
    if (polish.transformation_.allFinite() && !polish.correspondence_set_.empty() &&
        polish.fitness_ + o.icp_runaway_fitness_drop >= w.fitness) {
      w.dX_CgO = geometry::Pose::FromMatrix(polish.transformation_, 1e-4, "ICP transformation");
      w.fitness = polish.fitness_;
      w.inlier_rmse_m = polish.inlier_rmse_;
      w.color_ncc = ColorNcc(source, *target, polish.correspondence_set_);
      w.selection_score = score(w.fitness, w.color_ncc);
    }
  }
  r.timings.icp_ms = icp.ElapsedMs();
  r.dX_CgO = best.dX_CgO;
  r.fitness = best.fitness;
  r.inlier_rmse_m = best.inlier_rmse_m;
  r.color_ncc = best.color_ncc;
  bool fitness_ok = r.fitness >= o.min_fitness;
  std::string occlusion_note;
  if (o.occlusion_aware_fitness) {
    const DepthComparison seen = CompareWithLiveDepth(source, r.dX_CgO, live, o.depth_agreement_m);
    r.depth_agreement = seen.agreement;
    r.visible_fraction = seen.visible_fraction;
  }
  if (!fitness_ok && o.occlusion_aware_fitness) {
    const DepthComparison seen{r.depth_agreement, r.visible_fraction};
    fitness_ok = r.fitness >= o.min_fitness_occluded &&
                 seen.visible_fraction >= o.min_visible_fraction &&
                 seen.agreement >= o.min_depth_agreement;
    occlusion_note = "; against the live depth " + Num(seen.agreement) + " of the " +
                     Num(seen.visible_fraction) + " compared agree (needs min_fitness_occluded " +
                     Num(o.min_fitness_occluded) + ", min_visible_fraction " +
                     Num(o.min_visible_fraction) + ", min_depth_agreement " +
                     Num(o.min_depth_agreement) + ")";
  }
  if (!fitness_ok) {
    r.status = RegistrationStatus::kLowFitness;
    r.message =
        "best fitness " + Num(r.fitness) + " < min_fitness " + Num(o.min_fitness) + occlusion_note;
  } else if (r.inlier_rmse_m > o.max_inlier_rmse_m) {
    r.status = RegistrationStatus::kHighRmse;
    r.message = "best inlier RMSE " + Num(r.inlier_rmse_m) + " m > max_inlier_rmse_m " +
                Num(o.max_inlier_rmse_m);
  } else if (impl_->demo_textured && r.color_ncc < o.min_color_ncc) {
    r.status = RegistrationStatus::kColorMismatch;
    r.message = "best colour NCC " + Num(r.color_ncc) + " < min_color_ncc " + Num(o.min_color_ncc) +
                " (the textures do not line up)";
  } else {
    r.status = RegistrationStatus::kOk;
  }
  r.timings.total_ms = total.ElapsedMs();
  return r;
}

std::vector<CandidateRegistration> RegisterEachCandidate(const GlobalRegistration& registration,
                                                         const camera::RgbdFrame& live,
                                                         const SegmentationResult& segmentation) {
  std::vector<CandidateRegistration> out;
  if (segmentation.mask.empty()) return out;
  out.push_back({-1, segmentation.score, registration.Register(live, segmentation.mask)});
  for (std::size_t k = 0; k < segmentation.alternatives.size(); ++k) {
    const SegmentationAlternative& alt = segmentation.alternatives[k];
    out.push_back({static_cast<int>(k), alt.score, registration.Register(live, alt.mask)});
  }
  return out;
}

double CandidateSelectionScore(const GlobalRegistrationOptions& o, const RegistrationResult& r) {
  // Between masks (objects), the print decides more than the overlap (candidate_color_weight).
  return r.fitness + (o.select_by_color ? o.candidate_color_weight * r.color_ncc : 0.0);
}

RegistrationResult RegisterCandidates(const GlobalRegistration& registration,
                                      const camera::RgbdFrame& live,
                                      const SegmentationResult& segmentation, int* chosen) {
  if (chosen != nullptr) *chosen = -1;
  if (segmentation.mask.empty()) {
    RegistrationResult r;
    r.status = RegistrationStatus::kEmptyMask;
    r.message = "no segmentation mask (" + std::string(ToString(segmentation.status)) + ")";
    return r;
  }
  const GlobalRegistrationOptions& o = registration.options();
  std::vector<CandidateRegistration> all = RegisterEachCandidate(registration, live, segmentation);
  int best = -1;
  std::string refused;
  for (int i = 0; i < static_cast<int>(all.size()); ++i) {
    const CandidateRegistration& c = all[static_cast<std::size_t>(i)];
    if (!c.result.ok()) {
      if (c.alternative >= 0) {
        const SegmentationAlternative& alt =
            segmentation.alternatives[static_cast<std::size_t>(c.alternative)];
        refused += "; candidate " + std::to_string(alt.candidate) + " (score " +
                   Num(alt.score) + "): " + c.result.message;
      }
      continue;
    }
    if (best < 0 || CandidateSelectionScore(o, c.result) >
                        CandidateSelectionScore(o, all[static_cast<std::size_t>(best)].result)) {
      best = i;
    }
  }
  if (best >= 0) {
    if (chosen != nullptr) *chosen = all[static_cast<std::size_t>(best)].alternative;
    return std::move(all[static_cast<std::size_t>(best)].result);
  }
  RegistrationResult first = std::move(all.front().result);
  if (!refused.empty()) first.message += " (the other candidates: " + refused.substr(2) + ")";
  return first;
}

geometry::Pose BottleneckPriorFromGlobal(const geometry::Pose& X_RCg, const geometry::Pose& dX_CgO,
                                         const geometry::Pose& X_RB) {
  // Eq. (2): the object's pose change re-expressed in R, dX_RO = X_RCg dX_CgO X_RCg⁻¹, moves the
  // demo bottleneck rigidly with the object.
  return X_RCg * dX_CgO * X_RCg.inverse() * X_RB;
}

}  // namespace odil::perception
