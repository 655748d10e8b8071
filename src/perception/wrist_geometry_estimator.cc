#include "odil/perception/wrist_geometry_estimator.h"

#include <open3d/geometry/KDTreeFlann.h>
#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <stdexcept>

#include "odil/camera/intrinsics.h"
#include "odil/camera/point_cloud.h"
#include "odil/geometry/so3.h"
#include "odil/perception/random_seed.h"
#include "open3d_convert.h"
#include "silhouette_term.h"

namespace odil::perception {
namespace {

namespace reg = open3d::pipelines::registration;
using geometry::Matrix6d;
using geometry::Pose;
using geometry::Vector6d;
using O3dCloud = open3d::geometry::PointCloud;

void Require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("WristGeometryOptions.") + what);
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

std::vector<Eigen::Vector3d> Downsampled(const std::vector<Eigen::Vector3d>& points,
                                         double voxel_m) {
  O3dCloud cloud;
  cloud.points_ = points;
  return cloud.VoxelDownSample(voxel_m)->points_;
}

Eigen::Matrix4d ToMatrix(const Pose& X) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = X.rotation().toRotationMatrix();
  T.topRightCorner<3, 1>() = X.translation();
  return T;
}

Pose FromMatrix(const Eigen::Matrix4d& T) {
  return Pose(Eigen::Quaterniond(T.topLeftCorner<3, 3>()).normalized(), T.topRightCorner<3, 1>());
}

std::string Direction(const char* what, const Eigen::Vector3d& axis) {
  char text[96];
  const Eigen::Vector3d a = axis.normalized();
  std::snprintf(text, sizeof(text), "%s (%.2f, %.2f, %.2f)", what, a.x(), a.y(), a.z());
  return text;
}

/// The image rectangle of `box` (camera frame), grown by margin_px; the whole frame if the box
/// reaches behind min_depth_m.
cv::Rect ProjectedBox(const camera::Intrinsics& K, const Eigen::AlignedBox3d& box,
                      double min_depth_m, int margin_px) {
  double u_min = K.width, u_max = -1.0, v_min = K.height, v_max = -1.0;
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d p = box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(corner));
    if (p.z() <= min_depth_m) return cv::Rect(0, 0, K.width, K.height);
    const Eigen::Vector2d px = camera::Project(K, p);
    u_min = std::min(u_min, px.x());
    u_max = std::max(u_max, px.x());
    v_min = std::min(v_min, px.y());
    v_max = std::max(v_max, px.y());
  }
  const int u0 = std::max(0, static_cast<int>(std::floor(u_min)) - margin_px);
  const int v0 = std::max(0, static_cast<int>(std::floor(v_min)) - margin_px);
  const int u1 = std::min(K.width - 1, static_cast<int>(std::ceil(u_max)) + margin_px);
  const int v1 = std::min(K.height - 1, static_cast<int>(std::ceil(v_max)) + margin_px);
  if (u1 < u0 || v1 < v0) return cv::Rect();
  return cv::Rect(u0, v0, u1 - u0 + 1, v1 - v0 + 1);
}

/// The live points inside `box` (in the camera frame), lifted at every options.live_stride-th
/// pixel of the box's image: only the pixels the box projects to are visited (the whole frame
/// took 10 ms at 640x480, the box's image a fraction of that).
O3dCloud LiftInBox(const camera::RgbdFrame& frame, const Eigen::AlignedBox3d& box,
                   const WristGeometryOptions& o) {
  O3dCloud cloud;
  const camera::Intrinsics& K = frame.intrinsics;
  const cv::Rect image = ProjectedBox(K, box, o.min_depth_m, 0);
  const int u0 = image.x, u1 = image.x + image.width - 1;
  const int v0 = image.y, v1 = image.y + image.height - 1;
  for (int v = v0; v <= v1; v += o.live_stride) {
    const float* row = frame.depth_m.ptr<float>(v);
    for (int u = u0; u <= u1; u += o.live_stride) {
      const double z = row[u];
      if (!(z >= o.min_depth_m && z <= o.max_depth_m)) continue;  // Also NaN and 0.
      const Eigen::Vector3d p = camera::Lift(K, u, v, z);
      if (box.contains(p)) cloud.points_.push_back(p);
    }
  }
  return cloud;
}

/// The point-to-plane normal equations at X in object-centred coordinates ξ' = [δu; δθ] about
/// c_Cw: residual n·(p - q) per bottleneck point with a live point within max_distance_m, row
/// J = [n; (p - c) × n].
struct GeometricEquations {
  Matrix6d H = Matrix6d::Zero();
  Vector6d g = Vector6d::Zero();
  double sum_r2 = 0.0;
  int matched = 0;
};
GeometricEquations Geometric(const std::vector<Eigen::Vector3d>& p_CwB, const O3dCloud& live,
                             const open3d::geometry::KDTreeFlann& tree, const Pose& X,
                             const Eigen::Vector3d& c_Cw, double max_distance_m) {
  GeometricEquations out;
  std::vector<int> index(1);
  std::vector<double> distance2(1);
  for (const Eigen::Vector3d& b : p_CwB) {
    const Eigen::Vector3d p = X * b;
    if (tree.SearchHybrid(p, max_distance_m, 1, index, distance2) < 1) continue;
    const Eigen::Vector3d& q = live.points_[static_cast<std::size_t>(index[0])];
    const Eigen::Vector3d& n = live.normals_[static_cast<std::size_t>(index[0])];
    const double r = n.dot(p - q);
    Vector6d J;
    J.head<3>() = n;
    J.tail<3>() = (p - c_Cw).cross(n);
    out.H += J * J.transpose();
    out.g += J * r;
    out.sum_r2 += r * r;
    ++out.matched;
  }
  return out;
}

/// X moved by ξ' = [δu; δθ] about c_Cw: p' = Exp(δθ)(p - c) + c + δu.
Pose MovedAbout(const Pose& X, const Vector6d& step, const Eigen::Vector3d& c_Cw) {
  const Eigen::Quaterniond dR = geometry::ExpSO3(step.tail<3>());
  return Pose(dR * X.rotation(), dR * (X.translation() - c_Cw) + c_Cw + step.head<3>());
}

/// The unobserved subspace (orthonormal columns, [δu; L δθ]) as the translations and rotations
/// it contains. Its eigenvectors alone would not do: their eigenvalues are all ~0, so any
/// rotation of them within the subspace is as good (a plane's two shifts and its turn come out
/// mixed), but the subspace's translation and rotation parts are well defined: the directions at
/// least half in one part (singular value of that part >= 1/√2).
void DescribeUnobserved(const Eigen::Matrix<double, 6, Eigen::Dynamic>& basis,
                        WristGeometryEstimate* out) {
  if (basis.cols() == 0) return;
  auto directions = [](const Eigen::MatrixXd& part) {
    std::vector<Eigen::Vector3d> axes;
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(part, Eigen::ComputeThinU);
    for (int k = 0; k < svd.singularValues().size(); ++k) {
      if (svd.singularValues()(k) >= M_SQRT1_2) axes.push_back(svd.matrixU().col(k).normalized());
    }
    return axes;
  };
  out->unobserved_translations = directions(basis.topRows<3>());
  out->unobserved_rotations = directions(basis.bottomRows<3>());
  for (const Eigen::Vector3d& a : out->unobserved_translations) {
    out->unobserved += (out->unobserved.empty() ? "" : "; ") + Direction("translation along", a);
  }
  for (const Eigen::Vector3d& a : out->unobserved_rotations) {
    out->unobserved += (out->unobserved.empty() ? "" : "; ") + Direction("rotation about", a);
  }
  if (out->unobserved.empty()) out->unobserved = "a combination of translation and rotation";
}

/// The pseudo-inverse Gauss-Newton step for `information` and `gradient` in the object-centred
/// coordinates, solved on the scaled matrix (rotation x the object's radius, so both parts are
/// in metres): a direction that no term observes (a cylinder's turn about its axis) takes no
/// step. Returns the step and, in *scaled_norm, its scaled length.
Vector6d PseudoInverseStep(const Matrix6d& information, const Vector6d& gradient,
                           const Vector6d& scale, double* scaled_norm) {
  const Matrix6d S_inv = scale.cwiseInverse().asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(S_inv * information * S_inv);
  const double floor = 1e-9 * std::max(1e-300, eig.eigenvalues().maxCoeff());
  Vector6d step_scaled = Vector6d::Zero();
  const Vector6d b = -(S_inv * gradient);
  for (int k = 0; k < 6; ++k) {
    const double lambda = eig.eigenvalues()(k);
    if (lambda > floor) {
      step_scaled += eig.eigenvectors().col(k) * (eig.eigenvectors().col(k).dot(b) / lambda);
    }
  }
  *scaled_norm = step_scaled.norm();
  return S_inv * step_scaled;
}

/// What FitWithOutline needs of the estimator: the bottleneck object and the options.
struct OutlineModel {
  const std::vector<Eigen::Vector3d>& p_CwB;
  const std::vector<Eigen::Vector3d>& p_CwB_coarse;
  const Eigen::Vector3d& centroid_CwB;
  const Vector6d& scale;
  const internal::SilhouetteModel& silhouette;
  const WristGeometryOptions& options;
};

struct OutlineFit {
  Pose X;  ///< The joint fit, or the ICP's solution if the outline was not used.
  /// The outline's equations at X; empty (num_points 0) if it was not used.
  internal::SilhouetteNormalEquations silhouette;
  std::string note;  ///< What became of the outline, for the estimate's message.
};

/// Joint Gauss-Newton on the shape (point-to-plane rows) and the outline (docs/stage2.md,
/// "Silhouette term"), from the ICP's solution X_icp: the shape holds what it observes, the
/// outline pulls the rest. The outline is refused, and X_icp kept, if too few of its points
/// are inliers or their RMS is too high at the end.
OutlineFit FitWithOutline(const OutlineModel& m, const camera::RgbdFrame& live,
                          const O3dCloud& fine, const open3d::geometry::KDTreeFlann& tree,
                          const Pose& X_icp) {
  const WristGeometryOptions& o = m.options;
  OutlineFit fit;
  fit.X = X_icp;
  Eigen::AlignedBox3d predicted;
  for (const Eigen::Vector3d& p : m.p_CwB_coarse) predicted.extend(X_icp * p);
  const internal::LiveSilhouette live_silhouette = m.silhouette.Observe(
      live, ProjectedBox(live.intrinsics, predicted, o.min_depth_m, o.silhouette_margin_px),
      o.silhouette_min_points);
  if (live_silhouette.empty()) {
    fit.note = "no object-coloured region in view";
    return fit;
  }
  const double geometric_variance = o.correlation_factor * o.min_sigma_m * o.min_sigma_m;
  Pose X = X_icp;
  for (int iteration = 0; iteration < o.silhouette_iterations; ++iteration) {
    const Eigen::Vector3d c_Cw = X * m.centroid_CwB;
    const GeometricEquations geo = Geometric(m.p_CwB, fine, tree, X, c_Cw, o.fine_correspondence_m);
    const internal::SilhouetteNormalEquations outline =
        internal::SilhouetteEquations(m.silhouette.contour_CwB(), live_silhouette, live.intrinsics,
                                      X, c_Cw, o.silhouette_huber_px);
    if (outline.num_points == 0) break;
    const double silhouette_variance = o.silhouette_correlation_factor *
                                       std::pow(o.silhouette_sigma_px * outline.metres_per_px, 2);
    const Matrix6d information = geo.H / geometric_variance + outline.H / silhouette_variance;
    const Vector6d gradient = geo.g / geometric_variance + outline.g / silhouette_variance;
    double scaled_norm = 0.0;
    X = MovedAbout(X, PseudoInverseStep(information, gradient, m.scale, &scaled_norm), c_Cw);
    if (scaled_norm < 1e-5) break;  // 10 µm, or 10 µm of the object's radius.
  }
  const internal::SilhouetteNormalEquations outline =
      internal::SilhouetteEquations(m.silhouette.contour_CwB(), live_silhouette, live.intrinsics, X,
                                    X * m.centroid_CwB, o.silhouette_huber_px);
  const double inliers =
      outline.num_points > 0 ? static_cast<double>(outline.num_inliers) / outline.num_points : 0.0;
  char note[160];
  if (outline.num_points < o.silhouette_min_points || inliers < o.silhouette_min_inlier_fraction ||
      outline.rms_px > o.silhouette_max_rms_px) {
    std::snprintf(note, sizeof(note),
                  "outline refused: %d of %d points within %.0f px, RMS %.1f px (needs %.0f %%, "
                  "%.1f px)",
                  outline.num_inliers, outline.num_points, 3.0 * o.silhouette_huber_px,
                  outline.rms_px, 100.0 * o.silhouette_min_inlier_fraction,
                  o.silhouette_max_rms_px);
    fit.note = note;
    return fit;  // X_icp, and no outline equations.
  }
  std::snprintf(note, sizeof(note), "outline %d points, RMS %.1f px", outline.num_points,
                outline.rms_px);
  fit.note = note;
  fit.X = X;
  fit.silhouette = outline;
  return fit;
}

}  // namespace

const char* ToString(WristGeometryStatus status) {
  switch (status) {
    case WristGeometryStatus::kOk:
      return "kOk";
    case WristGeometryStatus::kInvalidInput:
      return "kInvalidInput";
    case WristGeometryStatus::kTooFewPoints:
      return "kTooFewPoints";
    case WristGeometryStatus::kPoorFit:
      return "kPoorFit";
    case WristGeometryStatus::kUnobservable:
      return "kUnobservable";
  }
  return "?";
}

void WristGeometryOptions::Validate() const {
  Require(fine_voxel_m > 0.0 && coarse_voxel_m >= fine_voxel_m && coarse_voxel_m <= 0.05,
          "voxels: need 0 < fine_voxel_m <= coarse_voxel_m <= 0.05 m");
  Require(normal_radius_m > fine_voxel_m, "normal_radius_m must be > fine_voxel_m");
  Require(fine_correspondence_m > 0.0 && coarse_correspondence_m >= fine_correspondence_m,
          "correspondences: need 0 < fine_correspondence_m <= coarse_correspondence_m");
  Require(coarse_max_iterations >= 1 && fine_max_iterations >= 1,
          "coarse_max_iterations / fine_max_iterations must be >= 1");
  Require(crop_margin_m >= 0.0, "crop_margin_m must be >= 0");
  Require(live_stride >= 1 && live_stride <= 16, "live_stride must be in [1, 16]");
  Require(min_depth_m >= 0.0 && max_depth_m > min_depth_m, "need 0 <= min_depth_m < max_depth_m");
  Require(min_points >= 6, "min_points must be >= 6");
  Require(min_fitness > 0.0 && min_fitness <= 1.0, "min_fitness must be in (0, 1]");
  Require(max_rmse_m > 0.0, "max_rmse_m must be > 0");
  Require(min_sigma_m > 0.0, "min_sigma_m must be > 0");
  Require(correlation_factor >= 1.0, "correlation_factor must be >= 1");
  Require(min_information_fraction >= 0.0 && min_information_fraction < 1.0,
          "min_information_fraction must be in [0, 1)");
  Require(max_observed_std_m > 0.0 && unobserved_std_m > max_observed_std_m,
          "need 0 < max_observed_std_m < unobserved_std_m");
  Require(min_observed_dofs >= 1 && min_observed_dofs <= 6, "min_observed_dofs must be in [1, 6]");
  Require(max_correction_m > 0.0 && max_correction_rad > 0.0,
          "max_correction_m and max_correction_rad must be > 0");
  Require(silhouette_contour_step_px >= 1 && silhouette_contour_step_px <= 64,
          "silhouette_contour_step_px must be in [1, 64]");
  Require(silhouette_margin_px >= 0 && silhouette_margin_px <= 1000,
          "silhouette_margin_px must be in [0, 1000]");
  Require(silhouette_min_points >= 6, "silhouette_min_points must be >= 6");
  Require(silhouette_sigma_px > 0.0, "silhouette_sigma_px must be > 0");
  Require(silhouette_correlation_factor >= 1.0, "silhouette_correlation_factor must be >= 1");
  Require(silhouette_huber_px > 0.0, "silhouette_huber_px must be > 0");
  Require(silhouette_iterations >= 1 && silhouette_iterations <= 100,
          "silhouette_iterations must be in [1, 100]");
  Require(silhouette_min_inlier_fraction >= 0.0 && silhouette_min_inlier_fraction <= 1.0,
          "silhouette_min_inlier_fraction must be in [0, 1]");
  Require(silhouette_max_rms_px > 0.0, "silhouette_max_rms_px must be > 0");
}

WristGeometryEstimator::WristGeometryEstimator(const camera::RgbdFrame& bottleneck,
                                               const cv::Mat& bottleneck_mask,
                                               const WristGeometryOptions& options)
    : options_(options) {
  options_.Validate();
  std::string why;
  if (!camera::ValidateFrame(bottleneck, &why)) {
    throw std::invalid_argument("WristGeometryEstimator: bottleneck frame: " + why);
  }
  if (!camera::ValidateMask(bottleneck_mask, bottleneck.intrinsics, &why)) {
    throw std::invalid_argument("WristGeometryEstimator: bottleneck mask: " + why);
  }
  UseOneLibraryThread();
  const camera::PointCloud object = camera::DepthToPointCloud(
      bottleneck, bottleneck_mask, 1, options_.min_depth_m, options_.max_depth_m);
  if (object.empty()) {
    throw std::invalid_argument(
        "WristGeometryEstimator: the bottleneck mask has no pixel with valid depth");
  }
  p_CwB_ = Downsampled(object.points, options_.fine_voxel_m);
  p_CwB_coarse_ = Downsampled(object.points, options_.coarse_voxel_m);
  for (const Eigen::Vector3d& p : p_CwB_) centroid_CwB_ += p;
  centroid_CwB_ /= static_cast<double>(p_CwB_.size());
  double sum2 = 0.0;
  for (const Eigen::Vector3d& p : p_CwB_) sum2 += (p - centroid_CwB_).squaredNorm();
  radius_m_ = std::max(options_.fine_voxel_m, std::sqrt(sum2 / static_cast<double>(p_CwB_.size())));
  internal::SilhouetteModelOptions outline;
  outline.contour_step_px = options_.silhouette_contour_step_px;
  outline.min_depth_m = options_.min_depth_m;
  outline.max_depth_m = options_.max_depth_m;
  silhouette_ =
      std::make_shared<const internal::SilhouetteModel>(bottleneck, bottleneck_mask, outline);
}

WristGeometryEstimate WristGeometryEstimator::Estimate(const camera::RgbdFrame& live,
                                                       const Pose& X_CwCwB_guess) const {
  const internal::Stopwatch clock;
  WristGeometryEstimate out;
  const WristGeometryOptions& o = options_;
  auto done = [&](WristGeometryStatus status, std::string message) {
    out.status = status;
    out.message = std::move(message);
    out.total_ms = clock.ElapsedMs();
    if (!out.ok()) {
      out.X_CwCwB = Pose::Identity();
      out.covariance.setZero();
    }
    return out;
  };
  std::string why;
  if (!camera::ValidateFrame(live, &why)) {
    return done(WristGeometryStatus::kInvalidInput, "live wrist frame: " + why);
  }
  if (!X_CwCwB_guess.translation().allFinite() || !X_CwCwB_guess.rotation().coeffs().allFinite()) {
    return done(WristGeometryStatus::kInvalidInput, "the guess is not finite");
  }
  out.num_bottleneck_points = static_cast<int>(p_CwB_.size());
  if (out.num_bottleneck_points < o.min_points) {
    return done(WristGeometryStatus::kTooFewPoints,
                "the bottleneck object has " + std::to_string(out.num_bottleneck_points) +
                    " points with depth (needs " + std::to_string(o.min_points) + ")");
  }
  UseOneLibraryThread();
  try {
    // The live points near where the guess puts the object.
    Eigen::AlignedBox3d box;
    for (const Eigen::Vector3d& p : p_CwB_coarse_) box.extend(X_CwCwB_guess * p);
    box.min().array() -= o.crop_margin_m;
    box.max().array() += o.crop_margin_m;
    const O3dCloud target = LiftInBox(live, box, o);
    std::shared_ptr<O3dCloud> fine = target.VoxelDownSample(o.fine_voxel_m);
    out.num_live_points = static_cast<int>(fine->points_.size());
    if (out.num_live_points < o.min_points) {
      return done(WristGeometryStatus::kTooFewPoints,
                  "the live wrist depth has " + std::to_string(out.num_live_points) +
                      " points where the object should be (needs " + std::to_string(o.min_points) +
                      "): it is out of view or has no depth");
    }
    // Normals facing the camera (the origin of Cw): point-to-plane needs only their line, but a
    // consistent sign keeps the residuals' sign meaningful.
    fine->EstimateNormals(open3d::geometry::KDTreeSearchParamHybrid(o.normal_radius_m, 15), false);
    fine->OrientNormalsTowardsCameraLocation(Eigen::Vector3d::Zero());

    // Coarse then fine point-to-plane ICP, bottleneck (source) onto live (target): T = δ.
    O3dCloud source_coarse, source_fine;
    source_coarse.points_ = p_CwB_coarse_;
    source_fine.points_ = p_CwB_;
    const reg::TransformationEstimationPointToPlane point_to_plane;
    const reg::RegistrationResult coarse = reg::RegistrationICP(
        source_coarse, *fine, o.coarse_correspondence_m, ToMatrix(X_CwCwB_guess), point_to_plane,
        reg::ICPConvergenceCriteria(1e-7, 1e-7, o.coarse_max_iterations));
    const reg::RegistrationResult result = reg::RegistrationICP(
        source_fine, *fine, o.fine_correspondence_m, coarse.transformation_, point_to_plane,
        reg::ICPConvergenceCriteria(1e-8, 1e-8, o.fine_max_iterations));
    const Pose X_icp = FromMatrix(result.transformation_);
    if (!X_icp.translation().allFinite() || !X_icp.rotation().coeffs().allFinite()) {
      return done(WristGeometryStatus::kPoorFit, "the registration diverged");
    }

    // Object-centred coordinates ξ' = [δu; δθ]: δu moves the object's centroid, δθ turns it
    // about the centroid, so that a turn and a shift are told apart by the object's shape rather
    // than by its distance from the camera.
    open3d::geometry::KDTreeFlann tree(*fine);
    Pose X = X_icp;
    Vector6d scale;
    scale << 1.0, 1.0, 1.0, radius_m_, radius_m_, radius_m_;
    internal::SilhouetteNormalEquations silhouette;
    std::string silhouette_note;
    if (o.use_silhouette && silhouette_ &&
        static_cast<int>(silhouette_->contour_CwB().size()) >= o.silhouette_min_points) {
      const OutlineFit fit = FitWithOutline(
          {p_CwB_, p_CwB_coarse_, centroid_CwB_, scale, *silhouette_, o}, live, *fine, tree, X_icp);
      X = fit.X;
      silhouette = fit.silhouette;
      silhouette_note = fit.note;
      if (fit.silhouette.num_points > 0) {
        out.silhouette_points = fit.silhouette.num_points;
        out.silhouette_rms_px = fit.silhouette.rms_px;
      }
    }

    // The information matrix at the solution.
    const Eigen::Vector3d c_Cw = X * centroid_CwB_;
    const GeometricEquations geo = Geometric(p_CwB_, *fine, tree, X, c_Cw, o.fine_correspondence_m);
    const int matched = geo.matched;
    const double sum_r2 = geo.sum_r2;
    out.num_correspondences = matched;
    out.fitness = static_cast<double>(matched) / static_cast<double>(p_CwB_.size());
    out.rmse_m = matched > 0 ? std::sqrt(sum_r2 / matched) : 0.0;
    char text[320];
    if (out.fitness < o.min_fitness || out.rmse_m > o.max_rmse_m) {
      std::snprintf(text, sizeof(text),
                    "the shape does not fit: %d of %d object points (fitness %.2f, needs %.2f) "
                    "have a live surface within %.0f mm, RMS %.1f mm (limit %.1f mm)",
                    matched, out.num_bottleneck_points, out.fitness, o.min_fitness,
                    1e3 * o.fine_correspondence_m, 1e3 * out.rmse_m, 1e3 * o.max_rmse_m);
      return done(WristGeometryStatus::kPoorFit, text);
    }
    const double sigma =
        std::max(o.min_sigma_m, matched > 6 ? std::sqrt(sum_r2 / (matched - 6)) : o.min_sigma_m);
    const double variance = o.correlation_factor * sigma * sigma;
    Matrix6d information = geo.H / variance;
    if (silhouette.num_points > 0) {
      const double sigma_px = std::max(o.silhouette_sigma_px, silhouette.rms_px);
      information += silhouette.H / (o.silhouette_correlation_factor *
                                     std::pow(sigma_px * silhouette.metres_per_px, 2));
    }

    // Observability on the scaled matrix (rotation × the object's radius: both in metres).
    const Matrix6d S_inv = scale.cwiseInverse().asDiagonal();
    const Matrix6d geometric_scaled = S_inv * geo.H * S_inv;
    const Matrix6d silhouette_scaled = S_inv * silhouette.H * S_inv;
    const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(S_inv * information * S_inv);
    Matrix6d cov_scaled = Matrix6d::Zero();
    Matrix6d observed_projector = Matrix6d::Zero();
    Eigen::Matrix<double, 6, Eigen::Dynamic> unobserved(6, 0);
    out.observed_dofs = 0;
    for (int k = 0; k < 6; ++k) {
      const Vector6d v = eig.eigenvectors().col(k);
      const double lambda = eig.eigenvalues()(k);
      const double var = lambda > 0.0 ? 1.0 / lambda : std::numeric_limits<double>::infinity();
      // Both tests: the information per point rules out the noise of the normals (on a plane,
      // each normal's error of a few degrees gives every point a little in-plane "information"),
      // from the surface or from the outline; the std rules out too few points.
      const double per_point = v.dot(geometric_scaled * v) / static_cast<double>(matched);
      const double per_outline_point =
          silhouette.num_points > 0
              ? v.dot(silhouette_scaled * v) / static_cast<double>(silhouette.num_points)
              : 0.0;
      if (std::max(per_point, per_outline_point) >= o.min_information_fraction &&
          var <= o.max_observed_std_m * o.max_observed_std_m) {
        cov_scaled += var * v * v.transpose();
        observed_projector += v * v.transpose();
        ++out.observed_dofs;
      } else {
        cov_scaled += o.unobserved_std_m * o.unobserved_std_m * v * v.transpose();
        unobserved.conservativeResize(Eigen::NoChange, unobserved.cols() + 1);
        unobserved.col(unobserved.cols() - 1) = v;
      }
    }
    DescribeUnobserved(unobserved, &out);
    if (out.observed_dofs < o.min_observed_dofs) {
      return done(WristGeometryStatus::kUnobservable,
                  "the object's shape fixes " + std::to_string(out.observed_dofs) +
                      " of 6 directions (needs " + std::to_string(o.min_observed_dofs) + ")");
    }
    // ξ' = A ξ with ξ = [δt; δθ] the PoseError convention (rotation about Cw's origin): a turn
    // δθ about the origin moves the centroid by δθ × (c - t), so δu = δt + δθ × (c - t).
    Matrix6d A = Matrix6d::Identity();
    A.topRightCorner<3, 3>() = -Skew(c_Cw - X.translation());
    const Matrix6d A_inv = [&] {
      Matrix6d m = Matrix6d::Identity();
      m.topRightCorner<3, 3>() = Skew(c_Cw - X.translation());
      return m;
    }();
    const Matrix6d cov_centred =
        scale.cwiseInverse().asDiagonal() * cov_scaled * scale.cwiseInverse().asDiagonal();
    out.covariance = A_inv * cov_centred * A_inv.transpose();
    out.covariance = 0.5 * (out.covariance + out.covariance.transpose());

    // Keep the guess along the unobserved directions: only the observed part of the correction.
    const Vector6d correction = geometry::PoseError(X, X_CwCwB_guess);
    const Vector6d kept = A_inv * (scale.cwiseInverse().asDiagonal() *
                                   (observed_projector * (scale.asDiagonal() * (A * correction))));
    // ICP is local: a solution far from the guess is another fit (a box turned onto another
    // face, a mug's handle on the other side), not a refinement of it.
    const Vector6d kept_centred = A * kept;
    if (kept_centred.head<3>().norm() > o.max_correction_m ||
        kept_centred.tail<3>().norm() > o.max_correction_rad) {
      std::snprintf(text, sizeof(text),
                    "the fit moved the object %.0f mm and %.1f deg from the guess (limits %.0f mm, "
                    "%.1f deg): another fit, not a refinement of the guess",
                    1e3 * kept_centred.head<3>().norm(),
                    kept_centred.tail<3>().norm() * 180.0 / M_PI, 1e3 * o.max_correction_m,
                    o.max_correction_rad * 180.0 / M_PI);
      return done(WristGeometryStatus::kPoorFit, text);
    }
    out.X_CwCwB = Pose(geometry::ExpSO3(kept.tail<3>()) * X_CwCwB_guess.rotation(),
                       X_CwCwB_guess.translation() + kept.head<3>());
    std::snprintf(text, sizeof(text), "fitness %.2f, RMS %.1f mm, %d of 6 directions observed%s%s",
                  out.fitness, 1e3 * out.rmse_m, out.observed_dofs,
                  silhouette_note.empty() ? "" : "; ", silhouette_note.c_str());
    return done(WristGeometryStatus::kOk, text);
  } catch (const std::exception& e) {
    return done(WristGeometryStatus::kInvalidInput, std::string("Open3D: ") + e.what());
  }
}

Pose WristDeltaFromBottleneck(const Pose& X_RE, const Pose& X_ECw, const Pose& X_RBt) {
  return (X_RE * X_ECw).inverse() * X_RBt * X_ECw;
}

}  // namespace odil::perception
