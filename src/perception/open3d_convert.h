#pragma once
// Internal to odil_perception (never installed, never included from include/): the bridge to
// Open3D shared by the segmenter and the global registration, so that Open3D stays out of the
// public headers (it is a PRIVATE dependency of the module).

#include <open3d/geometry/PointCloud.h>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <tuple>
#include <vector>

#include "odil/camera/point_cloud.h"
#include "odil/perception/random_seed.h"

namespace odil::perception::internal {

/// Milliseconds elapsed since construction.
class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double ElapsedMs() const {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_)
        .count();
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

/// Points (and colours, if the cloud has them) of `cloud` as an Open3D cloud, same frame.
inline open3d::geometry::PointCloud ToOpen3D(const camera::PointCloud& cloud) {
  open3d::geometry::PointCloud out;
  out.points_ = cloud.points;
  if (cloud.colors.size() == cloud.points.size()) out.colors_ = cloud.colors;
  return out;
}

/// The subset of `cloud` at `indices` (points, colours, pixels).
inline camera::PointCloud Select(const camera::PointCloud& cloud,
                                 const std::vector<std::size_t>& indices) {
  camera::PointCloud out;
  const bool has_colors = cloud.colors.size() == cloud.points.size();
  out.points.reserve(indices.size());
  out.pixels.reserve(indices.size());
  if (has_colors) out.colors.reserve(indices.size());
  for (std::size_t i : indices) {
    out.points.push_back(cloud.points[i]);
    out.pixels.push_back(cloud.pixels[i]);
    if (has_colors) out.colors.push_back(cloud.colors[i]);
  }
  return out;
}

/// A plane n·p + d = 0 with |n| = 1, oriented so that the camera centre (the origin of the
/// cloud's frame) lies on the positive side: Height(p) > 0 above a table seen from above.
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset = 0.0;
  double Height(const Eigen::Vector3d& p) const { return normal.dot(p) + offset; }
};

struct PlaneFitParams {
  double distance_m = 0.008;      // RANSAC inlier band
  int iterations = 200;           // RANSAC iterations
  std::size_t max_points = 8000;  // RANSAC runs on an even subsample of at most this many points
};

/// The dominant plane of `points` (camera frame), found by Open3D's RANSAC on an even subsample
/// and refined by least squares on every inlier of the full set; also the inlier fraction of
/// the full set. nullopt when there are fewer than 3 points or no plane.
inline std::optional<std::pair<Plane, double>> FitDominantPlane(
    const std::vector<Eigen::Vector3d>& points, const PlaneFitParams& params) {
  if (points.size() < 3) return std::nullopt;
  open3d::geometry::PointCloud sample;
  const std::size_t step = std::max<std::size_t>(1, points.size() / params.max_points);
  sample.points_.reserve(points.size() / step + 1);
  for (std::size_t i = 0; i < points.size(); i += step) sample.points_.push_back(points[i]);
  if (sample.points_.size() < 3) return std::nullopt;
  Eigen::Vector4d model;
  std::vector<std::size_t> inliers;
  try {
    // SegmentPlane samples from Open3D's global engine: seeded here, the plane is a function
    // of the points alone (random_seed.h).
    constexpr std::uint32_t kSegmentPlaneSeed = 0x504c4e45;  // "PLNE"
    SeedOpen3dEngine(kSegmentPlaneSeed);
    std::tie(model, inliers) = sample.SegmentPlane(params.distance_m, 3, params.iterations);
  } catch (const std::exception&) {
    return std::nullopt;  // Open3D throws on degenerate input.
  }
  Eigen::Vector3d n = model.head<3>();
  const double norm = n.norm();
  if (inliers.size() < 3 || !(norm > 0.0)) return std::nullopt;
  Plane plane;
  plane.normal = n / norm;
  plane.offset = model[3] / norm;

  // Least-squares refinement on the full set's inliers (the sample's RANSAC plane is within the
  // band but tilted by up to band / extent); one pass is enough.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  std::size_t count = 0;
  for (const Eigen::Vector3d& p : points) {
    if (std::abs(plane.Height(p)) > params.distance_m) continue;
    centroid += p;
    scatter += p * p.transpose();
    ++count;
  }
  if (count < 3) return std::nullopt;
  centroid /= static_cast<double>(count);
  scatter = scatter / static_cast<double>(count) - centroid * centroid.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  Eigen::Vector3d refined = eig.eigenvectors().col(0);
  if (refined.dot(plane.normal) < 0.0) refined = -refined;
  plane.normal = refined;
  plane.offset = -refined.dot(centroid);
  if (plane.offset < 0.0) {  // Camera origin on the positive side.
    plane.normal = -plane.normal;
    plane.offset = -plane.offset;
  }
  std::size_t final_inliers = 0;
  for (const Eigen::Vector3d& p : points) {
    if (std::abs(plane.Height(p)) <= params.distance_m) ++final_inliers;
  }
  return std::make_pair(plane,
                        static_cast<double>(final_inliers) / static_cast<double>(points.size()));
}

}  // namespace odil::perception::internal
