#pragma once
// Live segmentation of the task object O in a global-camera image I_Cg (paper Section III-C:
// "This process necessitates a live segmentation of O in I_Cg"). The paper uses GroundedSAM;
// its weights are not available here, so odil ships two segmenters behind one interface, and a
// learned one can be plugged in later:
//   * GivenMaskSegmenter: returns a mask supplied by the user (or recorded with the demo);
//   * ClusterSegmenter: a geometric + appearance pipeline built once from the demo global frame
//     and its mask: table-plane removal, Euclidean clustering of what stands on the table, and a
//     similarity score of each cluster to the demo object (colour histogram, size, FPFH shape).
// See docs/stage1.md for the pipeline, every threshold and the measured accuracy.
//
// Masks are CV_8UC1 of the frame's size, 255 on the object (odil's convention, rgbd_frame.h).

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "odil/camera/rgbd_frame.h"

namespace odil::perception {

enum class SegmentationStatus {
  kOk,
  kInvalidInput,       ///< Malformed frame (types, sizes) or a frame of another camera.
  kNoTablePlane,       ///< Too little valid depth, or no dominant plane (ClusterSegmenter).
  kObjectNotVisible,   ///< Nothing stands on the table (no cluster) or the given mask is empty.
  kNoMatchingCluster,  ///< Clusters exist but none passes the gates and the minimum score.
  kAmbiguous,          ///< Best and runner-up scores closer than the configured margin.
};
const char* ToString(SegmentationStatus status);

/// Per-stage wall-clock time of one Segment call (ms).
struct SegmentationTimings {
  double lift_ms = 0.0;     ///< Depth -> points.
  double plane_ms = 0.0;    ///< Table plane RANSAC + above-table selection.
  double cluster_ms = 0.0;  ///< Region growing.
  double score_ms = 0.0;    ///< Descriptors (colour, size, FPFH) and scores of the clusters.
  double mask_ms = 0.0;     ///< Back-projection, refinement and closing of the mask.
  double total_ms = 0.0;
};

/// Similarity of one cluster to the demo object (ClusterSegmenter); the scores are in [0, 1].
struct ClusterCandidate {
  int num_points = 0;
  Eigen::Vector3d centroid_C = Eigen::Vector3d::Zero();  ///< Camera frame (m).
  double height_m = 0.0;        ///< Top of the cluster above the table (robust maximum).
  double major_extent_m = 0.0;  ///< Footprint on the table along its principal axis.
  double minor_extent_m = 0.0;  ///< Footprint across it.
  double color_similarity = 0.0;
  double size_similarity = 0.0;
  double shape_similarity = 0.0;  ///< 0 when not computed (rejected before FPFH).
  /// Weighted mean of the three similarities; 0 if rejected by the size gate; for a cluster
  /// rejected by the score bound, the score it would have with a perfect shape match.
  double score = 0.0;
  bool passed_gates = false;
  /// Which gate rejected it: "size" (a dimension off by more than max_size_ratio), "score"
  /// (cannot reach min_score even with s_shape = 1, so FPFH was skipped), or "" if none.
  std::string rejected_by;
  /// -1 for a cluster of the points above the table. Otherwise the index (into candidates) of
  /// the cluster this candidate was split from: the part of that cluster standing on a support
  /// plane found inside it (a block, a tilted board; see split_supports; its height and
  /// footprint are then measured from that plane, not from the table), or the part carrying the
  /// demo object's colours (split_by_color; support_tilt_rad 0, measured from the table).
  int parent = -1;
  /// Angle between the plane the candidate stands on and the table plane (0 on the table).
  double support_tilt_rad = 0.0;
};

/// A candidate other than the best, for a caller that verifies candidates (e.g. by
/// registration against the demo object, RegisterCandidates in global_registration.h): a look-
/// alike distractor can score above the task object on colour and size, which only the texture's
/// alignment tells apart.
struct SegmentationAlternative {
  int candidate = -1;  ///< Index into SegmentationResult::candidates.
  double score = 0.0;
  cv::Mat mask;  ///< CV_8UC1 of the frame's size, 255 on the candidate.
  Eigen::Vector4d support_plane_C = Eigen::Vector4d::Zero();  ///< As support_plane_C below.
  /// Outside the size or score gate, carried for its colour (see color_rescue_min_similarity).
  bool color_rescue = false;
};

struct SegmentationResult {
  SegmentationStatus status = SegmentationStatus::kInvalidInput;
  std::string message;  ///< Why, when status != kOk.
  /// CV_8UC1 of the live frame's size, 255 on the object. Empty unless status == kOk, except
  /// kAmbiguous, which keeps the best cluster's mask for diagnostics.
  cv::Mat mask;
  double score = 0.0;  ///< Best cluster's score (1 for a given mask).
  /// Second-best cluster's score (an upper bound if FPFH was skipped for it), 0 if there is none.
  double runner_up_score = 0.0;
  int num_clusters = 0;  ///< Clusters found above the table.
  /// Every cluster above the table, largest first, then the candidates split from them by colour
  /// and then those split on support planes (ClusterCandidate::parent), each in the order of
  /// their parents.
  std::vector<ClusterCandidate> candidates;
  int best_candidate = -1;  ///< Index into candidates, -1 if none.
  /// No candidate passed the gates and min_score, and the best is a colour rescue (see
  /// ClusterSegmenterOptions::color_rescue_min_similarity): a cluster outside the gates whose
  /// colours match the demo object's. Its score is then not comparable with min_score (0 if the
  /// size gate rejected it), min_score_margin is not applied, and `message` says why it was
  /// taken. Registration verifies it like any candidate.
  bool best_color_rescue = false;
  /// The plane the best candidate stands on (camera frame; unit normal towards the camera,
  /// n·p + d = 0 stored as (n, d)): the table, or the support it was split from. Zero if none.
  Eigen::Vector4d support_plane_C = Eigen::Vector4d::Zero();
  /// With status kOk or kAmbiguous: the next candidates that passed every gate and min_score,
  /// best first, one per cluster (a cluster and the parts split from it hold the same points;
  /// the best's own cluster is left out), at most ClusterSegmenterOptions::max_alternatives;
  /// then up to max_color_rescues candidates outside the gates whose colours match the demo's.
  std::vector<SegmentationAlternative> alternatives;
  SegmentationTimings timings;
  bool ok() const { return status == SegmentationStatus::kOk; }
};

/// Segments the task object in a live frame of the camera it was configured for.
class Segmenter {
 public:
  virtual ~Segmenter() = default;
  /// Never throws for an expected failure: a bad frame or an absent object is a status.
  [[nodiscard]] virtual SegmentationResult Segment(const camera::RgbdFrame& live) = 0;
  virtual std::string name() const = 0;
};

/// Returns a mask supplied by the user or the demonstration (e.g. a tool where the user paints
/// the object, or the object did not move). status kInvalidInput if the frame is malformed or
/// the mask is not CV_8UC1 of its size, kObjectNotVisible if the mask has no nonzero pixel.
class GivenMaskSegmenter : public Segmenter {
 public:
  /// Any type; the check against the frame happens in Segment.
  explicit GivenMaskSegmenter(cv::Mat mask) : mask_(std::move(mask)) {}
  void set_mask(cv::Mat mask) { mask_ = std::move(mask); }
  [[nodiscard]] SegmentationResult Segment(const camera::RgbdFrame& live) override;
  std::string name() const override { return "given_mask"; }

 private:
  cv::Mat mask_;
};

/// Every threshold of ClusterSegmenter. Distances are metres in the camera frame. The defaults
/// are tuned for the global D415 at 1280x720 seeing a tabletop at 0.6-1.3 m (docs/stage1.md).
struct ClusterSegmenterOptions {
  // --- Lifting ---
  /// Lift every stride-th pixel in rows and columns. 4 px at fx ≈ 926 px and 1 m is 4.3 mm
  /// between points: ~800 points on a 14 x 10 x 8 cm box, plenty for the statistics below, at
  /// 1/16 of the cost of lifting every pixel (the mask is then refined at full resolution).
  /// Measured in simulation: the same IoU as with 3 px, 40 % less time.
  int stride_px = 4;
  /// Depth range kept (m): the D415's minimum range at 1280x720 is ~0.45 m; beyond 2.5 m the
  /// depth noise (~1 cm) blurs table and object together.
  double min_depth_m = 0.3;
  double max_depth_m = 2.5;

  // --- Table plane ---
  /// RANSAC inlier band around the plane (m). σ_Z of the D415 at 1.3 m is ~2.6 mm (plus the
  /// correlated part): 8 mm is ~3σ, and far below any object's top.
  double plane_distance_m = 0.008;
  int plane_ransac_iterations = 200;  ///< Enough for a plane holding > 20 % of the points.
  /// RANSAC runs on an even subsample of at most this many points, then the plane is refit by
  /// least squares on all of its inliers: RANSAC's cost is iterations x points, and 8000
  /// points spread over the image fix the plane as well as all of them.
  int plane_fit_max_points = 8000;
  /// The plane must hold at least this fraction of the lifted points, else kNoTablePlane: a
  /// smaller "plane" is a wall or a box side, and everything above it would be wrong.
  double min_plane_inlier_fraction = 0.2;
  /// Points between min_height_m and max_height_m above the plane are object candidates (the
  /// rest is table, floor, or robot/people/backdrop above the workspace). 8 mm = the plane band.
  double min_height_m = 0.008;
  double max_height_m = 0.4;

  // --- Clustering (region growing on the organised lift grid) ---
  /// Two points above the table join the same cluster when they are within cluster_window_cells
  /// lift cells of each other in the image (2 bridges one cell of invalid depth) and within
  /// cluster_eps_m in space: the window's span (2 · stride · Z / f ≈ 11 mm at 1.3 m) on a face
  /// seen at up to ~45° incidence, far below the gap between two objects that do not touch.
  double cluster_eps_m = 0.015;
  int cluster_window_cells = 2;
  int min_cluster_points = 60;  ///< Smaller clusters (noise, edge fringes) are dropped.
  int max_clusters = 64;        ///< Largest clusters kept for scoring (bounds the run time).

  // --- Supports: an object lying on another object (a block, a tilted board) ---
  /// An object resting on a support touches it, so the two make one cluster above the table,
  /// whose size and colour match neither (the 6dof+ condition: the object tilted on a block).
  /// With split_supports, a cluster larger than the demo object (a dimension more than
  /// split_min_size_ratio of the demo's) is searched for up to max_support_planes planes
  /// (RANSAC with the table's band and iterations, each on the points the previous ones left);
  /// a plane of at least min_support_points points whose normal is within
  /// support_max_tilt_rad of the table's can carry an object: the cluster's points
  /// min_height_m..max_height_m above it are clustered again, and each part becomes a candidate
  /// measured from that plane. The unsplit cluster stays a candidate too, and the best score
  /// wins (docs/stage1.md: the measured scores and timings).
  bool split_supports = true;
  int max_support_planes = 3;
  /// 45°: steeper than any resting object tolerates with friction ~1 (tan 45° = 1), and
  /// below the 60°+ of a tilted block's side faces.
  double support_max_tilt_rad = 0.785;
  int min_support_points = 60;
  double split_min_size_ratio = 1.25;
  /// An object touching another of other colours on the table (uncover_scissor's sleeve lying
  /// against the scissors' handle) also makes one cluster larger than the demo object. With
  /// split_by_color, such a cluster (the same size test) is also split by the demo's colours:
  /// each point's colour bin gets the ratio weight min(1, p_demo(bin) / p_cluster(bin)) (histogram
  /// back-projection), the points of weight >= color_split_min_weight are clustered again on the
  /// lift grid, and each part becomes a candidate measured from the table (ClusterCandidate::parent
  /// is the cluster). On a cluster that is half task object, half something else, the object's
  /// bins weigh ~1 and the other's ~0; on the task object alone every bin weighs ~1, and a split
  /// that keeps 90 % of the points or more adds no candidate. Measured: uncover_scissor 4dof seed 3, a 211 x 49 mm cluster
  /// (the demo's sleeve: 91 x 35) refused by the size gate, the sleeve split from it.
  bool split_by_color = true;
  double color_split_min_weight = 0.5;

  // --- Descriptors ---
  /// Colour histogram: hue x saturation bins for chromatic points; points with saturation below
  /// achromatic_saturation (grey, white, black: hue undefined) go to value_bins value bins.
  /// Hue-saturation ignores most of the brightness change when a face turns to or from a light.
  int hue_bins = 16;
  int saturation_bins = 4;
  int value_bins = 4;
  double achromatic_saturation = 0.15;
  /// Normals and FPFH (Open3D) on clusters voxel-downsampled to shape_voxel_m (the mean
  /// histogram is a coarse shape signature; 8 mm keeps ~300 points on a 14 cm box):
  /// normal_radius_m = 2 voxels, fpfh_radius_m ~ a third of the object so the histogram sees
  /// edges and faces together.
  double shape_voxel_m = 0.008;
  double normal_radius_m = 0.016;
  double fpfh_radius_m = 0.04;

  // --- Scoring: score = (w_c s_colour + w_s s_size + w_f s_shape) / (w_c + w_s + w_f) ---
  /// Colour is the most specific cue between objects of similar size; size is robust to
  /// lighting; FPFH separates boxes from cylinders but varies with the visible faces, so it
  /// weighs least. Measured in simulation (docs/stage1.md): the box scores 0.95-0.99, the mug
  /// at most 0.29 (colour 0.01), the robot's links and the backdrop fail the size gate.
  double weight_color = 0.5;
  double weight_size = 0.3;
  double weight_shape = 0.2;
  /// s_size = exp(-½ (rms log-ratio of [height, major, minor] / size_sigma)²): a 25 % error in
  /// every dimension scores 0.61. The box's measured dimensions varied by < 8 % between views
  /// in simulation (the top face, seen from above, spans the footprint).
  double size_sigma = 0.25;
  /// Gate: a cluster with any dimension more than this factor bigger or smaller than the demo
  /// object's is rejected before FPFH (a wall, an arm, a crumb).
  double max_size_ratio = 2.0;
  /// Gate: the best cluster's score must reach this, else kNoMatchingCluster, unless a colour
  /// rescue exists (SegmentationResult::best_color_rescue).
  double min_score = 0.5;
  /// kAmbiguous when best - runner-up < this (0 disables the check: the caller reads the
  /// runner-up score).
  double min_score_margin = 0.0;
  /// How many other candidates (passing the gates and min_score, one per cluster) the result
  /// carries with their masks, for verification by registration (SegmentationAlternative). In
  /// the simulated 4dof+ / 6dof+ scenes the task object was at most the 2nd best (a look-alike
  /// distractor first); 3 leaves room. 0 disables.
  int max_alternatives = 3;
  /// Colour rescue: a candidate outside the size or score gate whose colour similarity to the
  /// demo object reaches this is also carried as an alternative (after the gated ones, the
  /// most similar first, one per cluster, at most max_color_rescues), so that registration can
  /// check it. The task object partly hidden, tilted on its support or merged with it leaves
  /// the size gate while its print still matches: on the 4dof+ / 6dof+ bench scenes where the
  /// task object was no candidate, its cluster had colour similarity 0.84-0.98 and the
  /// distractors and supports at most 0.78 (`odil bench stage1`). When no candidate passes the
  /// gates and min_score, the most similar rescue becomes the best (best_color_rescue). 0
  /// disables the rescue.
  double color_rescue_min_similarity = 0.8;
  int max_color_rescues = 2;

  // --- Mask ---
  /// A full-resolution pixel joins the mask if a nearby cluster point (within one lift cell)
  /// has a depth within this of the pixel's, and the pixel is above the table band.
  double mask_depth_tolerance_m = 0.015;
  /// Pixels of the mask must stand at least this high above the plane: below the clustering's
  /// min_height_m (the object's bottom rim belongs to it) but above ~2σ of the D415's depth
  /// noise, so the table just in front of the object stays out.
  double mask_min_height_m = 0.004;
  /// Morphological closing (ellipse, px, odd) filling holes of invalid depth inside the mask.
  int close_kernel_px = 7;

  /// Throws std::invalid_argument naming the bad field (e.g. "ClusterSegmenterOptions.stride_px:
  /// must be >= 1, got 0").
  void Validate() const;
};

/// The demo object's signature that the clusters are compared with.
struct ObjectSignature {
  std::vector<double> color_histogram;  ///< hue·saturation bins, then value bins; sums to 1.
  std::vector<double> fpfh_histogram;   ///< Mean FPFH (33 bins), normalised to sum 1.
  double height_m = 0.0;
  double major_extent_m = 0.0;
  double minor_extent_m = 0.0;
  int num_points = 0;
  Eigen::Vector3d centroid_C = Eigen::Vector3d::Zero();
};

/// ClusterSegmenter: built once from the demo global frame and the demo object's mask.
class ClusterSegmenter : public Segmenter {
 public:
  /// Builds the demo object's signature from the masked points above the demo's table plane
  /// (largest cluster among them). Throws std::invalid_argument (a user's bad input at
  /// load time) if the options are invalid, the frame is malformed, the mask is not CV_8UC1 of
  /// its size, no table plane is found, or the mask selects fewer than min_cluster_points points
  /// above the table.
  ClusterSegmenter(const camera::RgbdFrame& demo, const cv::Mat& demo_mask,
                   ClusterSegmenterOptions options = {});

  /// Segments the demo object in `live`, a frame of the same camera (same image size, else
  /// kInvalidInput). On success the mask is the best cluster's. Failures are statuses
  /// (SegmentationStatus); the mask is then empty, never a guess.
  [[nodiscard]] SegmentationResult Segment(const camera::RgbdFrame& live) override;
  std::string name() const override { return "cluster"; }

  const ObjectSignature& demo_signature() const { return demo_; }
  const ClusterSegmenterOptions& options() const { return options_; }

 private:
  ClusterSegmenterOptions options_;
  ObjectSignature demo_;
  int width_ = 0;
  int height_ = 0;
};

}  // namespace odil::perception
