#include "odil/perception/segmenter.h"

#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Feature.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "color_bins.h"
#include "odil/camera/intrinsics.h"
#include "odil/camera/point_cloud.h"
#include "odil/perception/random_seed.h"
#include "open3d_convert.h"

namespace odil::perception {
namespace {

using internal::Plane;
using internal::Stopwatch;

constexpr int kFpfhBins = 33;  // Open3D's FPFH: three 11-bin angle histograms.

// The q-quantile (q in [0, 1]) of `values` (reordered).
double Quantile(std::vector<double>& values, double q) {
  if (values.empty()) return 0.0;
  const std::size_t k =
      std::min(values.size() - 1, static_cast<std::size_t>(q * static_cast<double>(values.size())));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

int ColorBin(const Eigen::Vector3d& rgb, const ClusterSegmenterOptions& o) {
  return internal::ColorBin(rgb,
                            {o.hue_bins, o.saturation_bins, o.value_bins, o.achromatic_saturation});
}

std::vector<double> ColorHistogram(const camera::PointCloud& cloud,
                                   const ClusterSegmenterOptions& o) {
  std::vector<double> h(static_cast<std::size_t>(o.hue_bins * o.saturation_bins + o.value_bins),
                        0.0);
  if (cloud.colors.empty()) return h;
  for (const Eigen::Vector3d& c : cloud.colors) h[static_cast<std::size_t>(ColorBin(c, o))] += 1.0;
  for (double& x : h) x /= static_cast<double>(cloud.colors.size());
  return h;
}

// Mean FPFH of the cloud (voxel-downsampled), normalised to sum 1; empty if too few points
// (the shape similarity is then 0).
std::vector<double> MeanFpfh(const camera::PointCloud& cloud, const ClusterSegmenterOptions& o) {
  open3d::geometry::PointCloud pc;
  pc.points_ = cloud.points;
  std::shared_ptr<open3d::pipelines::registration::Feature> f;
  try {
    std::shared_ptr<open3d::geometry::PointCloud> down = pc.VoxelDownSample(o.shape_voxel_m);
    constexpr std::size_t kMinShapePoints = 10;  // Fewer give no meaningful histogram.
    if (down->points_.size() < kMinShapePoints) return {};
    down->EstimateNormals(open3d::geometry::KDTreeSearchParamHybrid(o.normal_radius_m, 30));
    down->OrientNormalsTowardsCameraLocation(Eigen::Vector3d::Zero());
    f = open3d::pipelines::registration::ComputeFPFHFeature(
        *down, open3d::geometry::KDTreeSearchParamHybrid(o.fpfh_radius_m, 100));
  } catch (const std::exception&) {
    return {};  // Open3D throws on degenerate input.
  }
  if (f->Dimension() != static_cast<std::size_t>(kFpfhBins) || f->Num() == 0) return {};
  const Eigen::VectorXd sum = f->data_.rowwise().sum();
  const double total = sum.sum();
  if (!(total > 0.0)) return {};
  std::vector<double> mean(kFpfhBins, 0.0);
  for (int i = 0; i < kFpfhBins; ++i) mean[static_cast<std::size_t>(i)] = sum[i] / total;
  return mean;
}

// Size, footprint and colour of a cluster (FPFH only if with_shape).
ObjectSignature Describe(const camera::PointCloud& cloud, const Plane& plane,
                         const ClusterSegmenterOptions& o, bool with_shape) {
  ObjectSignature sig;
  sig.num_points = static_cast<int>(cloud.size());
  std::vector<double> heights;
  heights.reserve(cloud.size());
  // An orthonormal basis (e1, e2) of the table plane.
  const Eigen::Vector3d& n = plane.normal;
  const Eigen::Vector3d helper =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d e1 = n.cross(helper).normalized();
  const Eigen::Vector3d e2 = n.cross(e1);
  std::vector<Eigen::Vector2d> q;
  q.reserve(cloud.size());
  Eigen::Vector2d mean2 = Eigen::Vector2d::Zero();
  for (const Eigen::Vector3d& p : cloud.points) {
    sig.centroid_C += p;
    heights.push_back(plane.Height(p));
    q.emplace_back(e1.dot(p), e2.dot(p));
    mean2 += q.back();
  }
  const double count = std::max<double>(1.0, static_cast<double>(cloud.size()));
  sig.centroid_C /= count;
  mean2 /= count;
  // Robust extremes: 2 % of the points may be edge fringes or noise.
  constexpr double kUpperQuantile = 0.98;
  constexpr double kLowerQuantile = 0.02;
  sig.height_m = Quantile(heights, kUpperQuantile);
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const Eigen::Vector2d& x : q) cov += (x - mean2) * (x - mean2).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov / count);
  const Eigen::Vector2d major_axis = eig.eigenvectors().col(1);
  const Eigen::Vector2d minor_axis = eig.eigenvectors().col(0);
  std::vector<double> a, b;
  a.reserve(q.size());
  b.reserve(q.size());
  for (const Eigen::Vector2d& x : q) {
    a.push_back(major_axis.dot(x - mean2));
    b.push_back(minor_axis.dot(x - mean2));
  }
  const double a_hi = Quantile(a, kUpperQuantile), a_lo = Quantile(a, kLowerQuantile);
  const double b_hi = Quantile(b, kUpperQuantile), b_lo = Quantile(b, kLowerQuantile);
  sig.major_extent_m = std::max(a_hi - a_lo, b_hi - b_lo);
  sig.minor_extent_m = std::min(a_hi - a_lo, b_hi - b_lo);
  sig.color_histogram = ColorHistogram(cloud, o);
  if (with_shape) sig.fpfh_histogram = MeanFpfh(cloud, o);
  return sig;
}

double Bhattacharyya(const std::vector<double>& p, const std::vector<double>& q) {
  if (p.size() != q.size() || p.empty()) return 0.0;
  double bc = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) bc += std::sqrt(p[i] * q[i]);
  return std::min(1.0, bc);
}

double Intersection(const std::vector<double>& p, const std::vector<double>& q) {
  if (p.size() != q.size() || p.empty()) return 0.0;
  double s = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) s += std::min(p[i], q[i]);
  return std::min(1.0, s);
}

// Points above the table: lift (optionally inside `mask`), fit the dominant plane on all lifted
// points, keep those in [min_height_m, max_height_m] (and inside the mask if given).
struct AboveTable {
  camera::PointCloud cloud;
  Plane plane;
};

SegmentationStatus LiftAboveTable(const camera::RgbdFrame& frame, const cv::Mat& mask,
                                  const ClusterSegmenterOptions& o, AboveTable* out,
                                  std::string* why, SegmentationTimings* t) {
  Stopwatch lift;
  const camera::PointCloud all =
      camera::DepthToPointCloud(frame, cv::Mat(), o.stride_px, o.min_depth_m, o.max_depth_m);
  t->lift_ms = lift.ElapsedMs();
  Stopwatch plane_watch;
  // Fewer points than this cannot hold a table and an object.
  constexpr std::size_t kMinLiftedPoints = 500;
  if (all.size() < kMinLiftedPoints) {
    *why = "only " + std::to_string(all.size()) + " pixels with valid depth in [" +
           std::to_string(o.min_depth_m) + ", " + std::to_string(o.max_depth_m) + "] m";
    return SegmentationStatus::kNoTablePlane;
  }
  internal::PlaneFitParams params;
  params.distance_m = o.plane_distance_m;
  params.iterations = o.plane_ransac_iterations;
  params.max_points = static_cast<std::size_t>(o.plane_fit_max_points);
  const auto fit = internal::FitDominantPlane(all.points, params);
  if (!fit || fit->second < o.min_plane_inlier_fraction) {
    *why = fit ? "dominant plane holds only " + std::to_string(fit->second) +
                     " of the points (min_plane_inlier_fraction " +
                     std::to_string(o.min_plane_inlier_fraction) + ")"
               : "no plane found";
    return SegmentationStatus::kNoTablePlane;
  }
  out->plane = fit->first;
  std::vector<std::size_t> keep;
  keep.reserve(all.size() / 8);
  for (std::size_t i = 0; i < all.size(); ++i) {
    const Eigen::Vector2i& px = all.pixels[i];
    if (!mask.empty() && mask.at<uint8_t>(px.y(), px.x()) == 0) continue;
    const double h = out->plane.Height(all.points[i]);
    if (h >= o.min_height_m && h <= o.max_height_m) keep.push_back(i);
  }
  out->cloud = internal::Select(all, keep);
  t->plane_ms = plane_watch.ElapsedMs();
  return SegmentationStatus::kOk;
}

// Region growing on the organised lift grid (each point is the cell (u, v) / stride): two
// points join when they are within cluster_window_cells cells of each other in the image and
// within cluster_eps_m in space. Linear in the number of points and deterministic; Open3D's
// DBSCAN on the same ~15k points above the table took 80-190 ms in simulation, this ~1 ms.
// Returns the clusters with at least min_cluster_points points, largest first, at most
// max_clusters of them.
std::vector<std::vector<std::size_t>> Cluster(const camera::PointCloud& cloud, int width,
                                              int height, const ClusterSegmenterOptions& o) {
  const int s = o.stride_px;
  const int gw = (width + s - 1) / s, gh = (height + s - 1) / s;
  std::vector<int> cell(static_cast<std::size_t>(gw) * static_cast<std::size_t>(gh), -1);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector2i& px = cloud.pixels[i];
    cell[static_cast<std::size_t>(px.y() / s) * static_cast<std::size_t>(gw) +
         static_cast<std::size_t>(px.x() / s)] = static_cast<int>(i);
  }
  std::vector<int> parent(cloud.size());
  for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<int>(i);
  auto find = [&parent](int x) {
    while (parent[static_cast<std::size_t>(x)] != x) {
      parent[static_cast<std::size_t>(x)] =
          parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
      x = parent[static_cast<std::size_t>(x)];
    }
    return x;
  };
  const double eps2 = o.cluster_eps_m * o.cluster_eps_m;
  const int w = o.cluster_window_cells;
  for (int j = 0; j < gh; ++j) {
    for (int i = 0; i < gw; ++i) {
      const int a = cell[static_cast<std::size_t>(j) * static_cast<std::size_t>(gw) +
                         static_cast<std::size_t>(i)];
      if (a < 0) continue;
      const Eigen::Vector3d& pa = cloud.points[static_cast<std::size_t>(a)];
      // Forward half of the window: each pair is visited once.
      for (int dj = 0; dj <= w && j + dj < gh; ++dj) {
        for (int di = dj == 0 ? 1 : -w; di <= w; ++di) {
          if (i + di < 0 || i + di >= gw) continue;
          const int b = cell[static_cast<std::size_t>(j + dj) * static_cast<std::size_t>(gw) +
                             static_cast<std::size_t>(i + di)];
          if (b < 0 || (cloud.points[static_cast<std::size_t>(b)] - pa).squaredNorm() > eps2) {
            continue;
          }
          const int ra = find(a), rb = find(b);
          if (ra != rb) parent[static_cast<std::size_t>(std::max(ra, rb))] = std::min(ra, rb);
        }
      }
    }
  }
  std::map<int, std::vector<std::size_t>> by_root;
  for (std::size_t i = 0; i < cloud.size(); ++i) by_root[find(static_cast<int>(i))].push_back(i);
  std::vector<std::vector<std::size_t>> clusters;
  for (auto& [root, indices] : by_root) {
    if (indices.size() >= static_cast<std::size_t>(o.min_cluster_points)) {
      clusters.push_back(std::move(indices));
    }
  }
  std::stable_sort(clusters.begin(), clusters.end(),
                   [](const auto& a, const auto& b) { return a.size() > b.size(); });
  if (clusters.size() > static_cast<std::size_t>(o.max_clusters)) {
    clusters.resize(static_cast<std::size_t>(o.max_clusters));
  }
  return clusters;
}

// A part of a cluster standing on a support plane found inside it.
struct SupportedPart {
  camera::PointCloud cloud;
  Plane plane;
  double tilt_rad = 0.0;
};

// The cluster's parts that stand on planes inside it (ClusterSegmenterOptions::split_supports):
// up to max_support_planes dominant planes, each fitted on the points the previous ones left;
// a plane tilted at most support_max_tilt_rad from the table, with min_support_points inliers,
// carries the cluster's points min_height_m..max_height_m above it, clustered again on the
// lift grid. The support's own faces lie on or below its top, so they drop out.
std::vector<SupportedPart> SplitOnSupports(const camera::PointCloud& cluster, const Plane& table,
                                           int width, int height,
                                           const ClusterSegmenterOptions& o) {
  std::vector<SupportedPart> parts;
  internal::PlaneFitParams params;
  params.distance_m = o.plane_distance_m;
  params.iterations = o.plane_ransac_iterations;
  params.max_points = static_cast<std::size_t>(o.plane_fit_max_points);
  std::vector<std::size_t> remaining(cluster.size());
  for (std::size_t i = 0; i < remaining.size(); ++i) remaining[i] = i;
  const double cos_max_tilt = std::cos(o.support_max_tilt_rad);
  for (int k = 0; k < o.max_support_planes; ++k) {
    if (remaining.size() < static_cast<std::size_t>(o.min_support_points)) break;
    std::vector<Eigen::Vector3d> points;
    points.reserve(remaining.size());
    for (std::size_t i : remaining) points.push_back(cluster.points[i]);
    const auto fit = internal::FitDominantPlane(points, params);
    if (!fit) break;
    const Plane& plane = fit->first;
    std::vector<std::size_t> rest, above;
    std::size_t inliers = 0;
    for (std::size_t i : remaining) {
      if (std::abs(plane.Height(cluster.points[i])) <= o.plane_distance_m) {
        ++inliers;
      } else {
        rest.push_back(i);
      }
    }
    if (inliers < static_cast<std::size_t>(o.min_support_points)) break;
    const double cos_tilt = plane.normal.dot(table.normal);
    if (cos_tilt >= cos_max_tilt) {
      for (std::size_t i = 0; i < cluster.size(); ++i) {
        const double h = plane.Height(cluster.points[i]);
        if (h >= o.min_height_m && h <= o.max_height_m) above.push_back(i);
      }
      const camera::PointCloud on_plane = internal::Select(cluster, above);
      for (const std::vector<std::size_t>& part : Cluster(on_plane, width, height, o)) {
        parts.push_back(
            {internal::Select(on_plane, part), plane, std::acos(std::min(1.0, cos_tilt))});
      }
    }
    remaining = std::move(rest);
  }
  return parts;
}

// The parts of a cluster that carry the demo object's colours (ClusterSegmenterOptions::
// split_by_color): histogram back-projection with the ratio weight min(1, p_demo / p_cluster)
// per colour bin, the points of weight >= color_split_min_weight clustered again on the lift grid.
std::vector<camera::PointCloud> SplitByColor(const camera::PointCloud& cluster,
                                             const std::vector<double>& demo_histogram, int width,
                                             int height, const ClusterSegmenterOptions& o) {
  std::vector<camera::PointCloud> parts;
  if (cluster.colors.size() != cluster.size()) return parts;
  const std::vector<double> own = ColorHistogram(cluster, o);
  std::vector<std::size_t> kept;
  for (std::size_t i = 0; i < cluster.size(); ++i) {
    const std::size_t bin = static_cast<std::size_t>(ColorBin(cluster.colors[i], o));
    // own[bin] > 0: this point is in it.
    if (std::min(1.0, demo_histogram[bin] / own[bin]) >= o.color_split_min_weight) {
      kept.push_back(i);
    }
  }
  // Nothing (or next to nothing: shading, edge fringes) to split off: the part would be the
  // cluster, already a candidate, scored again.
  if (kept.empty() || kept.size() * 10 >= cluster.size() * 9) return parts;
  const camera::PointCloud colored = internal::Select(cluster, kept);
  for (const std::vector<std::size_t>& part : Cluster(colored, width, height, o)) {
    parts.push_back(internal::Select(colored, part));
  }
  return parts;
}

// Full-resolution mask of a cluster lifted at o.stride_px: a pixel joins if one of the four
// lift cells around it holds a cluster point at a similar depth and the pixel itself stands
// above the table; then a closing fills holes of invalid depth.
cv::Mat ClusterMask(const camera::RgbdFrame& frame, const camera::PointCloud& cluster,
                    const Plane& plane, const ClusterSegmenterOptions& o) {
  const int s = o.stride_px;
  const int W = frame.intrinsics.width, H = frame.intrinsics.height;
  const int gw = (W + s - 1) / s, gh = (H + s - 1) / s;
  cv::Mat grid(gh, gw, CV_32FC1, cv::Scalar(0.0f));
  int u_min = W, u_max = -1, v_min = H, v_max = -1;
  for (std::size_t i = 0; i < cluster.size(); ++i) {
    const Eigen::Vector2i& px = cluster.pixels[i];
    grid.at<float>(px.y() / s, px.x() / s) = static_cast<float>(cluster.points[i].z());
    u_min = std::min(u_min, px.x());
    u_max = std::max(u_max, px.x());
    v_min = std::min(v_min, px.y());
    v_max = std::max(v_max, px.y());
  }
  cv::Mat mask(H, W, CV_8UC1, cv::Scalar(0));
  if (u_max < 0) return mask;
  u_min = std::max(0, u_min - s);
  v_min = std::max(0, v_min - s);
  u_max = std::min(W - 1, u_max + s);
  v_max = std::min(H - 1, v_max + s);
  const float tol = static_cast<float>(o.mask_depth_tolerance_m);
  for (int v = v_min; v <= v_max; ++v) {
    const float* z_row = frame.depth_m.ptr<float>(v);
    uint8_t* m_row = mask.ptr<uint8_t>(v);
    const int j0 = v / s;
    for (int u = u_min; u <= u_max; ++u) {
      const float z = z_row[u];
      if (!(z > 0.0f) || !std::isfinite(z)) continue;
      const int i0 = u / s;
      bool near = false;
      for (int j = j0; j <= std::min(j0 + 1, gh - 1) && !near; ++j) {
        for (int i = i0; i <= std::min(i0 + 1, gw - 1) && !near; ++i) {
          const float zc = grid.at<float>(j, i);
          near = zc > 0.0f && std::abs(zc - z) <= tol;
        }
      }
      if (!near) continue;
      if (plane.Height(camera::Lift(frame.intrinsics, u, v, z)) < o.mask_min_height_m) continue;
      m_row[u] = 255;
    }
  }
  if (o.close_kernel_px > 1) {
    const cv::Mat kernel = cv::getStructuringElement(
        cv::MORPH_ELLIPSE, cv::Size(o.close_kernel_px, o.close_kernel_px));
    cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, kernel);
  }
  return mask;
}

void Require(bool ok, const std::string& field, const std::string& what) {
  if (!ok) throw std::invalid_argument("ClusterSegmenterOptions." + field + ": " + what);
}

}  // namespace

const char* ToString(SegmentationStatus status) {
  switch (status) {
    case SegmentationStatus::kOk:
      return "ok";
    case SegmentationStatus::kInvalidInput:
      return "invalid input";
    case SegmentationStatus::kNoTablePlane:
      return "no table plane";
    case SegmentationStatus::kObjectNotVisible:
      return "object not visible";
    case SegmentationStatus::kNoMatchingCluster:
      return "no matching cluster";
    case SegmentationStatus::kAmbiguous:
      return "ambiguous";
  }
  return "unknown";
}

void ClusterSegmenterOptions::Validate() const {
  auto num = [](double x) {
    std::ostringstream s;
    s << x;
    return s.str();
  };
  Require(stride_px >= 1, "stride_px", "must be >= 1, got " + num(stride_px));
  Require(min_depth_m >= 0.0 && min_depth_m < max_depth_m, "min_depth_m",
          "need 0 <= min_depth_m < max_depth_m, got " + num(min_depth_m) + ", " + num(max_depth_m));
  Require(plane_distance_m > 0.0, "plane_distance_m", "must be > 0, got " + num(plane_distance_m));
  Require(plane_ransac_iterations >= 1, "plane_ransac_iterations",
          "must be >= 1, got " + num(plane_ransac_iterations));
  Require(plane_fit_max_points >= 3, "plane_fit_max_points",
          "must be >= 3, got " + num(plane_fit_max_points));
  Require(min_plane_inlier_fraction >= 0.0 && min_plane_inlier_fraction <= 1.0,
          "min_plane_inlier_fraction", "must be in [0, 1], got " + num(min_plane_inlier_fraction));
  Require(
      min_height_m >= 0.0 && min_height_m < max_height_m, "min_height_m",
      "need 0 <= min_height_m < max_height_m, got " + num(min_height_m) + ", " + num(max_height_m));
  Require(cluster_eps_m > 0.0, "cluster_eps_m", "must be > 0, got " + num(cluster_eps_m));
  Require(cluster_window_cells >= 1, "cluster_window_cells",
          "must be >= 1, got " + num(cluster_window_cells));
  Require(min_cluster_points >= 3, "min_cluster_points",
          "must be >= 3, got " + num(min_cluster_points));
  Require(max_clusters >= 1, "max_clusters", "must be >= 1, got " + num(max_clusters));
  Require(max_support_planes >= 0, "max_support_planes",
          "must be >= 0, got " + num(max_support_planes));
  Require(support_max_tilt_rad >= 0.0 && support_max_tilt_rad < M_PI / 2, "support_max_tilt_rad",
          "must be in [0, π/2), got " + num(support_max_tilt_rad));
  Require(min_support_points >= 3, "min_support_points",
          "must be >= 3, got " + num(min_support_points));
  Require(split_min_size_ratio >= 1.0, "split_min_size_ratio",
          "must be >= 1, got " + num(split_min_size_ratio));
  Require(color_split_min_weight > 0.0 && color_split_min_weight <= 1.0, "color_split_min_weight",
          "must be in (0, 1], got " + num(color_split_min_weight));
  Require(hue_bins >= 1, "hue_bins", "must be >= 1, got " + num(hue_bins));
  Require(saturation_bins >= 1, "saturation_bins", "must be >= 1, got " + num(saturation_bins));
  Require(value_bins >= 1, "value_bins", "must be >= 1, got " + num(value_bins));
  Require(achromatic_saturation >= 0.0 && achromatic_saturation < 1.0, "achromatic_saturation",
          "must be in [0, 1), got " + num(achromatic_saturation));
  Require(normal_radius_m > 0.0, "normal_radius_m", "must be > 0, got " + num(normal_radius_m));
  Require(fpfh_radius_m > 0.0, "fpfh_radius_m", "must be > 0, got " + num(fpfh_radius_m));
  Require(shape_voxel_m > 0.0, "shape_voxel_m", "must be > 0, got " + num(shape_voxel_m));
  Require(weight_color >= 0.0, "weight_color", "must be >= 0, got " + num(weight_color));
  Require(weight_size >= 0.0, "weight_size", "must be >= 0, got " + num(weight_size));
  Require(weight_shape >= 0.0, "weight_shape", "must be >= 0, got " + num(weight_shape));
  Require(weight_color + weight_size + weight_shape > 0.0, "weight_color",
          "the three weights must not all be 0");
  Require(size_sigma > 0.0, "size_sigma", "must be > 0, got " + num(size_sigma));
  Require(max_size_ratio > 1.0, "max_size_ratio", "must be > 1, got " + num(max_size_ratio));
  Require(min_score >= 0.0 && min_score <= 1.0, "min_score",
          "must be in [0, 1], got " + num(min_score));
  Require(min_score_margin >= 0.0 && min_score_margin <= 1.0, "min_score_margin",
          "must be in [0, 1], got " + num(min_score_margin));
  Require(max_alternatives >= 0, "max_alternatives", "must be >= 0, got " + num(max_alternatives));
  Require(color_rescue_min_similarity >= 0.0 && color_rescue_min_similarity <= 1.0,
          "color_rescue_min_similarity", "must be in [0, 1], got " + num(color_rescue_min_similarity));
  Require(max_color_rescues >= 0, "max_color_rescues",
          "must be >= 0, got " + num(max_color_rescues));
  Require(mask_depth_tolerance_m > 0.0, "mask_depth_tolerance_m",
          "must be > 0, got " + num(mask_depth_tolerance_m));
  Require(mask_min_height_m >= 0.0, "mask_min_height_m",
          "must be >= 0, got " + num(mask_min_height_m));
  Require(close_kernel_px >= 0 && (close_kernel_px <= 1 || close_kernel_px % 2 == 1),
          "close_kernel_px", "must be 0, 1 or an odd number, got " + num(close_kernel_px));
}

SegmentationResult GivenMaskSegmenter::Segment(const camera::RgbdFrame& live) {
  SegmentationResult r;
  std::string why;
  if (!camera::ValidateFrame(live, &why)) {
    r.message = "live frame: " + why;
    return r;
  }
  if (!camera::ValidateMask(mask_, live.intrinsics, &why)) {
    r.message = "given mask: " + why;
    return r;
  }
  if (cv::countNonZero(mask_) == 0) {
    r.status = SegmentationStatus::kObjectNotVisible;
    r.message = "the given mask is empty";
    return r;
  }
  r.status = SegmentationStatus::kOk;
  r.mask = mask_.clone();
  r.score = 1.0;
  return r;
}

ClusterSegmenter::ClusterSegmenter(const camera::RgbdFrame& demo, const cv::Mat& demo_mask,
                                   ClusterSegmenterOptions options)
    : options_(std::move(options)) {
  UseOneLibraryThread();  // Deterministic Open3D (random_seed.h).
  options_.Validate();
  std::string why;
  if (!camera::ValidateFrame(demo, &why)) {
    throw std::invalid_argument("ClusterSegmenter: demo frame: " + why);
  }
  if (!camera::ValidateMask(demo_mask, demo.intrinsics, &why)) {
    throw std::invalid_argument("ClusterSegmenter: demo mask: " + why);
  }
  width_ = demo.intrinsics.width;
  height_ = demo.intrinsics.height;
  AboveTable above;
  SegmentationTimings unused;
  if (LiftAboveTable(demo, demo_mask, options_, &above, &why, &unused) != SegmentationStatus::kOk) {
    throw std::invalid_argument("ClusterSegmenter: demo frame: " + why);
  }
  // The largest cluster inside the mask: drops mask pixels that bled onto other surfaces.
  const std::vector<std::vector<std::size_t>> clusters =
      Cluster(above.cloud, width_, height_, options_);
  if (clusters.empty()) {
    throw std::invalid_argument(
        "ClusterSegmenter: the demo mask selects " + std::to_string(above.cloud.size()) +
        " points above the table and no cluster of >= " +
        std::to_string(options_.min_cluster_points) + " (is the mask on the object?)");
  }
  demo_ = Describe(internal::Select(above.cloud, clusters.front()), above.plane, options_, true);
}

SegmentationResult ClusterSegmenter::Segment(const camera::RgbdFrame& live) {
  UseOneLibraryThread();  // Deterministic Open3D (random_seed.h).
  Stopwatch total;
  SegmentationResult r;
  std::string why;
  if (!camera::ValidateFrame(live, &why)) {
    r.message = "live frame: " + why;
    return r;
  }
  if (live.intrinsics.width != width_ || live.intrinsics.height != height_) {
    r.message = "live frame is " + std::to_string(live.intrinsics.width) + "x" +
                std::to_string(live.intrinsics.height) + " but the demo frame was " +
                std::to_string(width_) + "x" + std::to_string(height_) +
                " (stage 1 compares two images of the same global camera)";
    return r;
  }
  AboveTable above;
  r.status = LiftAboveTable(live, cv::Mat(), options_, &above, &r.message, &r.timings);
  if (r.status != SegmentationStatus::kOk) {
    r.timings.total_ms = total.ElapsedMs();
    return r;
  }

  Stopwatch cluster_watch;
  const std::vector<std::vector<std::size_t>> clusters =
      Cluster(above.cloud, width_, height_, options_);
  r.timings.cluster_ms = cluster_watch.ElapsedMs();
  r.num_clusters = static_cast<int>(clusters.size());
  if (clusters.empty()) {
    r.status = SegmentationStatus::kObjectNotVisible;
    r.message =
        "nothing stands on the table (" + std::to_string(above.cloud.size()) +
        " points above it, no cluster of >= " + std::to_string(options_.min_cluster_points) + ")";
    r.timings.total_ms = total.ElapsedMs();
    return r;
  }

  Stopwatch score_watch;
  const ClusterSegmenterOptions& o = options_;
  const double log_max_ratio = std::log(o.max_size_ratio);
  const double log_split_ratio = std::log(o.split_min_size_ratio);
  const double weight_sum = o.weight_color + o.weight_size + o.weight_shape;
  const double dims_demo[3] = {demo_.height_m, demo_.major_extent_m, demo_.minor_extent_m};
  // log(live / demo) of dimension k of [height, major, minor] (the size gate's and score's).
  const auto log_size_ratio = [&dims_demo](const ClusterCandidate& c, int k) {
    const double dims_live[3] = {c.height_m, c.major_extent_m, c.minor_extent_m};
    return std::log(std::max(dims_live[k], 1e-4) / std::max(dims_demo[k], 1e-4));
  };
  // Every candidate's cloud and the plane it stands on (for its size and its mask).
  std::vector<camera::PointCloud> cluster_clouds;
  std::vector<Plane> cluster_planes;
  cluster_clouds.reserve(clusters.size());
  // Scores one candidate; `larger` receives whether a dimension exceeds the demo's by more
  // than split_min_size_ratio (the cluster may hold the object and its support).
  auto score_candidate = [&](const camera::PointCloud& cloud, const Plane& plane, bool* larger) {
    const ObjectSignature sig = Describe(cloud, plane, o, false);
    ClusterCandidate c;
    c.num_points = sig.num_points;
    c.centroid_C = sig.centroid_C;
    c.height_m = sig.height_m;
    c.major_extent_m = sig.major_extent_m;
    c.minor_extent_m = sig.minor_extent_m;
    // log ratios of [height, major, minor]; a degenerate dimension counts as a gate failure.
    double sum_sq = 0.0;
    bool size_ok = true;
    if (larger != nullptr) *larger = false;
    for (int k = 0; k < 3; ++k) {
      const double lr = log_size_ratio(c, k);
      size_ok = size_ok && std::abs(lr) <= log_max_ratio;
      if (larger != nullptr && lr > log_split_ratio) *larger = true;
      sum_sq += lr * lr;
    }
    const double rms = std::sqrt(sum_sq / 3.0);
    c.size_similarity = std::exp(-0.5 * (rms / o.size_sigma) * (rms / o.size_sigma));
    c.color_similarity = Bhattacharyya(sig.color_histogram, demo_.color_histogram);
    // The score with a perfect shape match: FPFH (the costly term) is only computed for
    // clusters that could still reach min_score.
    const double bound =
        (o.weight_color * c.color_similarity + o.weight_size * c.size_similarity + o.weight_shape) /
        weight_sum;
    if (!size_ok) {
      c.rejected_by = "size";
    } else if (bound < o.min_score) {
      c.rejected_by = "score";
      c.score = bound;
    } else {
      if (o.weight_shape > 0.0) {
        c.shape_similarity = Intersection(MeanFpfh(cloud, o), demo_.fpfh_histogram);
      }
      c.score = (o.weight_color * c.color_similarity + o.weight_size * c.size_similarity +
                 o.weight_shape * c.shape_similarity) /
                weight_sum;
      c.passed_gates = true;
    }
    return c;
  };
  std::vector<int> to_split;  // Clusters larger than the demo object.
  for (const std::vector<std::size_t>& indices : clusters) {
    cluster_clouds.push_back(internal::Select(above.cloud, indices));
    cluster_planes.push_back(above.plane);
    bool larger = false;
    r.candidates.push_back(score_candidate(cluster_clouds.back(), above.plane, &larger));
    if ((o.split_supports || o.split_by_color) && larger) {
      to_split.push_back(static_cast<int>(r.candidates.size()) - 1);
    }
  }
  for (int parent : to_split) {
    if (!o.split_by_color) break;
    for (camera::PointCloud& part :
         SplitByColor(cluster_clouds[static_cast<std::size_t>(parent)], demo_.color_histogram,
                      width_, height_, o)) {
      ClusterCandidate c = score_candidate(part, above.plane, nullptr);
      c.parent = parent;
      r.candidates.push_back(c);
      cluster_clouds.push_back(std::move(part));
      cluster_planes.push_back(above.plane);
    }
  }
  for (int parent : to_split) {
    if (!o.split_supports) break;
    for (SupportedPart& part : SplitOnSupports(cluster_clouds[static_cast<std::size_t>(parent)],
                                               above.plane, width_, height_, o)) {
      ClusterCandidate c = score_candidate(part.cloud, part.plane, nullptr);
      c.parent = parent;
      c.support_tilt_rad = part.tilt_rad;
      r.candidates.push_back(c);
      cluster_clouds.push_back(std::move(part.cloud));
      cluster_planes.push_back(part.plane);
    }
  }
  // The best passes every gate; the runner-up is the next best of the candidates within the
  // size gate (its score is an upper bound if it was pruned by the score bound), leaving out
  // the best's own parent and the other parts of it: they hold the same points.
  auto family = [&r](int i) {
    const int p = r.candidates[static_cast<std::size_t>(i)].parent;
    return p < 0 ? i : p;
  };
  int best = -1, second = -1;
  for (int i = 0; i < static_cast<int>(r.candidates.size()); ++i) {
    const ClusterCandidate& c = r.candidates[static_cast<std::size_t>(i)];
    if (c.passed_gates &&
        (best < 0 || c.score > r.candidates[static_cast<std::size_t>(best)].score)) {
      best = i;
    }
  }
  for (int i = 0; i < static_cast<int>(r.candidates.size()); ++i) {
    const ClusterCandidate& c = r.candidates[static_cast<std::size_t>(i)];
    if (i == best || c.rejected_by == "size") continue;
    if (best >= 0 && family(i) == family(best)) continue;
    if (second < 0 || c.score > r.candidates[static_cast<std::size_t>(second)].score) second = i;
  }
  r.timings.score_ms = score_watch.ElapsedMs();
  // The colour rescues (see color_rescue_min_similarity): outside the gates, but coloured like
  // the demo object, most similar first.
  std::vector<int> rescues;
  if (o.color_rescue_min_similarity > 0.0 && o.max_color_rescues > 0) {
    for (int i = 0; i < static_cast<int>(r.candidates.size()); ++i) {
      const ClusterCandidate& c = r.candidates[static_cast<std::size_t>(i)];
      if (!c.passed_gates && c.color_similarity >= o.color_rescue_min_similarity) {
        rescues.push_back(i);
      }
    }
    std::stable_sort(rescues.begin(), rescues.end(), [&r](int a, int b) {
      return r.candidates[static_cast<std::size_t>(a)].color_similarity >
             r.candidates[static_cast<std::size_t>(b)].color_similarity;
    });
  }
  const double best_score = best >= 0 ? r.candidates[static_cast<std::size_t>(best)].score : 0.0;
  if (best < 0 || best_score < o.min_score) {
    std::ostringstream msg;
    msg << r.candidates.size() << " clusters, ";
    if (best < 0) {
      msg << "none within the size gate (max_size_ratio " << o.max_size_ratio
          << ") able to reach min_score " << o.min_score;
    } else {
      msg << "best score " << best_score << " < min_score " << o.min_score;
    }
    // No gated candidate, but one coloured like the demo object and no bigger than it (within
    // max_size_ratio: what hides part of an object makes it smaller, never bigger): it becomes
    // the best, for registration to verify. A plain object half hidden leaves the size gate,
    // and a plain look-alike of another colour cannot reach min_score, so without this the
    // object in view of the camera is "not found" (hang_pan 4dof+ with plain task objects,
    // seeds 1-2: the pan's handle hidden, colour similarity 0.97).
    const auto no_bigger = [&](int i) {
      for (int k = 0; k < 3; ++k) {
        if (log_size_ratio(r.candidates[static_cast<std::size_t>(i)], k) > log_max_ratio) {
          return false;
        }
      }
      return true;
    };
    const auto it = std::find_if(rescues.begin(), rescues.end(), no_bigger);
    if (it == rescues.end()) {
      r.best_candidate = best;
      r.score = best_score;
      if (second >= 0) r.runner_up_score = r.candidates[static_cast<std::size_t>(second)].score;
      r.status = SegmentationStatus::kNoMatchingCluster;
      r.message = msg.str();
      r.timings.total_ms = total.ElapsedMs();
      return r;
    }
    const int rescued = *it;
    rescues.erase(it);
    second = best;  // The gated one below min_score, if any, is the runner-up.
    best = rescued;
    r.best_color_rescue = true;
    msg << "; candidate " << rescued << " (colour similarity "
        << r.candidates[static_cast<std::size_t>(rescued)].color_similarity << ", "
        << (r.candidates[static_cast<std::size_t>(rescued)].rejected_by.empty()
                ? std::string("below min_score")
                : "outside the " + r.candidates[static_cast<std::size_t>(rescued)].rejected_by +
                      " gate")
        << ") taken for its colour";
    r.message = msg.str();
  }
  r.best_candidate = best;
  r.score = r.candidates[static_cast<std::size_t>(best)].score;
  if (second >= 0) r.runner_up_score = r.candidates[static_cast<std::size_t>(second)].score;

  Stopwatch mask_watch;
  const Plane& support = cluster_planes[static_cast<std::size_t>(best)];
  r.support_plane_C << support.normal, support.offset;
  r.mask = ClusterMask(live, cluster_clouds[static_cast<std::size_t>(best)], support, o);
  // The alternatives: the best candidate of each other family that passed, best first.
  std::vector<int> order;
  for (int i = 0; i < static_cast<int>(r.candidates.size()); ++i) {
    if (r.candidates[static_cast<std::size_t>(i)].passed_gates &&
        r.candidates[static_cast<std::size_t>(i)].score >= o.min_score &&
        family(i) != family(best)) {
      order.push_back(i);
    }
  }
  std::stable_sort(order.begin(), order.end(), [&r](int a, int b) {
    return r.candidates[static_cast<std::size_t>(a)].score >
           r.candidates[static_cast<std::size_t>(b)].score;
  });
  std::vector<int> families_taken = {family(best)};
  auto add_alternative = [&](int i, bool rescue) {
    families_taken.push_back(family(i));
    SegmentationAlternative alt;
    alt.candidate = i;
    alt.score = r.candidates[static_cast<std::size_t>(i)].score;
    alt.color_rescue = rescue;
    const Plane& plane = cluster_planes[static_cast<std::size_t>(i)];
    alt.support_plane_C << plane.normal, plane.offset;
    alt.mask = ClusterMask(live, cluster_clouds[static_cast<std::size_t>(i)], plane, o);
    r.alternatives.push_back(std::move(alt));
  };
  auto taken = [&](int i) {
    return std::find(families_taken.begin(), families_taken.end(), family(i)) !=
           families_taken.end();
  };
  for (int i : order) {
    if (static_cast<int>(r.alternatives.size()) >= o.max_alternatives) break;
    if (!taken(i)) add_alternative(i, false);
  }
  // Colour rescues: outside the gates, but coloured like the demo object.
  int added = r.best_color_rescue ? 1 : 0;
  for (int i : rescues) {
    if (added >= o.max_color_rescues) break;
    if (taken(i)) continue;
    add_alternative(i, true);
    ++added;
  }
  r.timings.mask_ms = mask_watch.ElapsedMs();
  if (!r.best_color_rescue && r.score - r.runner_up_score < o.min_score_margin) {
    r.status = SegmentationStatus::kAmbiguous;
    std::ostringstream msg;
    msg << "best score " << r.score << " and runner-up " << r.runner_up_score
        << " closer than min_score_margin " << o.min_score_margin;
    r.message = msg.str();
  } else {
    r.status = SegmentationStatus::kOk;
  }
  r.timings.total_ms = total.ElapsedMs();
  return r;
}

}  // namespace odil::perception
