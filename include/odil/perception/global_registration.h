#pragma once
// Stage One of 3-VS (paper Section III-C): partial point cloud registration (PPCR) of the task
// object between the demo bottleneck image I^B_Cg and the live image I_Cg of the global camera,
// estimating the object's pose change in the camera frame δT^O_Cg (here dX_CgO), and Eq. (2),
// which turns it into the initial bottleneck estimate. The paper uses FPFH + FGR + ICP (Section
// IV-A). odil makes several initial poses: FGR and RANSAC on FPFH matches, each also turned by
// 180° about the table normal (FPFH cannot tell a box from itself turned by 180°), and a sweep
// of turns about the table normal with the footprints' centres aligned; it refines them by
// coarse point-to-plane ICP, then coloured ICP for the best few, scores them by fitness and
// colour agreement, polishes the winner by point-to-plane ICP, and refuses a poor result. See
// docs/stage1.md for the pipeline, every threshold and the measured accuracy.

#include <Eigen/Core>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "odil/camera/rgbd_frame.h"
#include "odil/geometry/pose.h"
#include "odil/perception/segmenter.h"

namespace odil::perception {

/// Every threshold of GlobalRegistration. Distances in metres; defaults for the global D415 at
/// 1280x720 and tabletop objects of ~5-30 cm at 0.6-1.3 m (docs/stage1.md).
struct GlobalRegistrationOptions {
  // --- Object clouds ---
  /// Lift every stride-th masked pixel; the voxel grid below sets the final density anyway, and
  /// 2 px (~2 mm at 1 m) still fills every 5 mm voxel.
  int stride_px = 2;
  double min_depth_m = 0.3;  ///< Depth range kept (the D415's minimum range is ~0.45 m).
  double max_depth_m = 2.5;
  /// Voxel size (m) of the fine clouds (ICP refinement, fitness, colour NCC). 5 mm is ~2σ of
  /// the D415's depth noise at 1.3 m and gives ~1500 points on a 14 x 10 x 8 cm box at 0.9 m;
  /// the cost of every step grows with the point count.
  double voxel_m = 0.005;
  /// The fine clouds thinned to this (m) for FPFH, FGR, RANSAC and the coarse ICP (~2.5x fewer
  /// points): the global steps only need to land in ICP's capture range.
  double coarse_voxel_m = 0.008;
  /// Statistical outlier removal (Open3D): drop points whose mean distance to their
  /// outlier_neighbors nearest neighbours exceeds the mean by outlier_std_ratio σ (flying pixels
  /// at silhouettes, mask pixels on the background). outlier_neighbors = 0 disables it.
  int outlier_neighbors = 16;
  double outlier_std_ratio = 2.0;
  /// Fewer points than this (after downsampling) in either cloud: kTooFewPoints.
  int min_points = 60;
  /// Normals (on the fine cloud, towards the camera): radius 2.5 voxels, enough neighbours for
  /// a stable plane fit and small enough not to round the box's edges. FPFH (on the coarse
  /// cloud): radius ~4 coarse voxels, at most fpfh_max_neighbors neighbours (~45 points lie
  /// within 3 cm at 8 mm; the cap bounds the cost on dense clouds).
  double normal_radius_m = 0.0125;
  double fpfh_radius_m = 0.03;
  int fpfh_max_neighbors = 40;

  // --- Global hypotheses ---
  bool use_fgr = true;  ///< Fast Global Registration (Zhou et al. 2016) on FPFH matches.
  /// FGR's final correspondence distance (absolute, m): Open3D's recommendation of half a
  /// (coarse) voxel.
  double fgr_max_correspondence_m = 0.004;
  int fgr_iterations = 64;
  bool use_ransac = true;  ///< RANSAC on FPFH correspondences (3-point samples).
  double ransac_max_correspondence_m = 0.012;  ///< Inlier distance (1.5 coarse voxels).
  /// Cap on samples (it stops earlier at ransac_confidence, rarely on partial views): each
  /// sample that passes the checkers costs a nearest-neighbour pass over the demo cloud. In
  /// simulation 1500 and 4000 gave the same results over 30 trials; 4000 cost ~10 ms more.
  int ransac_max_iterations = 1500;
  double ransac_confidence = 0.999;
  /// Edge-length consistency of a sample (Open3D's checker): the lengths of the triangle edges in
  /// the two clouds must agree to this ratio.
  double ransac_edge_similarity = 0.9;
  /// Each global hypothesis is also tried turned by k·360°/yaw_hypotheses (k = 1..n-1) about the
  /// table normal through the centre of the live object's footprint: FPFH is blind to a box's
  /// symmetries (the 180° turn), colour is not (see select_by_color). 1 disables; 2 adds the
  /// half-turn (90° confusions are covered by the table sweep below).
  int yaw_hypotheses = 2;
  /// The table sweep: the demo object's footprint centre moved onto the live one and turned by
  /// k·360°/table_yaw_hypotheses (k = 0..n-1) about the table normal. Independent of the
  /// features, it covers the common case of an object slid and turned on the table (the
  /// paper's 4-DoF setting) when FPFH matches are poor; 8 steps leave at most 22.5° for ICP to
  /// close. 0 disables.
  int table_yaw_hypotheses = 8;
  /// The support sweep, for an object lying tilted on a support (6-DoF changes): the plane the
  /// live object rests on is fitted (RANSAC, the table's 8 mm band) to the live pixels in a
  /// ring of support_ring_px around the live mask, up to support_planes planes (each on what
  /// the previous left). A plane of at least support_min_points points tilted by
  /// support_min_tilt_rad..support_max_tilt_rad from the table carries the object: the demo's
  /// table normal is turned onto it (the object lay on the same face in the demo), the
  /// footprints' centres (measured along each normal) are aligned, and the pose is turned by
  /// k·360°/support_yaw_hypotheses about the support normal; the global hypotheses are also
  /// turned by k·360°/yaw_hypotheses about it. Every rotation that takes the table normal onto
  /// the support normal is one of these turns, so this covers the tilt as the table sweep
  /// covers the yaw. 0 disables. A plane within support_min_tilt_rad of the table is the table
  /// (or parallel to it): the table sweep already covers it. Measured in docs/stage1.md.
  int support_yaw_hypotheses = 8;
  /// The table and support sweeps also start from the two ends of the live footprint's major
  /// axis (the demo footprint's centre put half the excess length from the live centre) when the
  /// live footprint is longer than the demo's by more than 2 slide_min_m: the mask then holds
  /// the object and something touching it (split_blocks' joined pair registered against block_a
  /// alone: from the centre, ICP slid onto block_b, 50-60 mm off, in 7 of 10 6dof+ scenes).
  bool slide_hypotheses = true;
  double slide_min_m = 0.01;
  int support_ring_px = 20;
  int support_planes = 2;
  int support_min_points = 40;
  double support_min_tilt_rad = 0.05;
  double support_max_tilt_rad = 0.785;

  // --- ICP: coarse for every initial pose, refine the best few, polish the winner ---
  /// Coarse: point-to-plane ICP of the coarse demo cloud onto the fine live cloud with
  /// icp_coarse_correspondence_m, which pulls in a pose up to ~1.5 cm and ~20° off; it only
  /// has to reach the right basin (icp_coarse_max_iterations).
  double icp_coarse_correspondence_m = 0.015;
  int icp_coarse_max_iterations = 15;
  /// Coarse results that agree to this (translation of the demo object's centroid, m, and
  /// rotation, rad) converged to the same pose and count once. 5 mm / 2° is well inside the
  /// coarse pass's capture range.
  double duplicate_translation_m = 0.005;
  double duplicate_rotation_rad = 0.035;
  /// Refine: the distinct coarse results whose score (see color_weight) is within
  /// refine_score_window of the best coarse score, at most max_refined_hypotheses of them, are
  /// refined on the full clouds with icp_fine_correspondence_m (1.5 voxels, which also rejects
  /// background fringes and defines the reported fitness). In simulation the winner had the
  /// best coarse score in 29 of 30 trials, and was 0.26 below it in the other.
  double icp_fine_correspondence_m = 0.0075;
  int icp_refine_max_iterations = 15;
  double refine_score_window = 0.3;
  int max_refined_hypotheses = 4;
  /// With colored_icp the refinement is Open3D's coloured ICP (Park et al. 2017: point-to-plane
  /// plus a photometric term on the live colour gradient), else plain point-to-plane. The
  /// photometric term stops a textured box's partial view from sliding along its faces, which
  /// geometry alone does not constrain (measured in simulation: a 2.7 cm slide in 1 of 30
  /// trials without it). lambda_geometric: the weight of the geometric term (Open3D's default).
  bool colored_icp = true;
  double colored_icp_lambda_geometric = 0.968;
  /// Polish: the selected hypothesis gets a final point-to-plane pass (up to
  /// icp_max_iterations), since the photometric term biases the optimum by 1-5 mm
  /// (voxel-averaged colours differ between the two views). Only with colored_icp.
  int icp_max_iterations = 30;
  /// ICP stops when fitness and RMSE change by less than this (relative) between iterations.
  double icp_relative_tolerance = 1e-5;
  /// Run-away guards. Point-to-plane ICP can run away when the overlap constrains a direction
  /// poorly (a small object seen mostly through one face, a tilted object's partial view; it
  /// then ends at fitness ~0). The coarse pass keeps its start when ICP lowers the fitness at
  /// all; the polish keeps the refined pose when it lowers the fitness by more than
  /// icp_runaway_fitness_drop (noise). The coloured refinement has no guard: it trades some
  /// geometric overlap for the texture's alignment by design, a drift of it is caught by the
  /// polish, and a guard there changed the 4dof results but none of the 6dof+ ones
  /// (docs/stage1.md, "The ICP guards").
  double icp_runaway_fitness_drop = 0.02;

  // --- Selection and acceptance ---
  /// Each refined hypothesis scores fitness + color_weight · NCC, NCC being the mean per-channel
  /// normalised cross-correlation of the colours of its ICP correspondences (1: the textures
  /// line up; ~0: they do not; 0 for an untextured object, which leaves fitness alone). The
  /// best score wins; scores within score_tie of it are tied and go to the lowest inlier RMSE.
  /// Why colour: partial views overlap more in a wrong pose than in the right one once the
  /// object has turned by ~60° (the faces seen in the demo face away), and a box's half-turn
  /// fits its geometry as well as the right pose; in the simulator the right pose has NCC
  /// 0.79-0.93 and wrong ones < 0.45, while its fitness can trail a 90°-wrong pose by ~0.1.
  /// 0.5 outweighs that trail and stays below the NCC gap. select_by_color = false gives the
  /// paper's rule: the best fitness, ties (score_tie) to the lowest RMSE.
  bool select_by_color = true;
  double color_weight = 0.5;
  double score_tie = 0.01;
  /// Weight of NCC when RegisterCandidates compares the accepted results of different masks
  /// (the segmenter's best and its alternatives): fitness + candidate_color_weight · NCC. Between
  /// objects the question is which one carries the demo's print, and fitness also measures how
  /// much of each is in view: a tilted or occluded task object overlaps the demo cloud less than
  /// a look-alike lying fully visible on the table. Measured with `odil bench stage1 --trials 3`
  /// (docs/bench-stage1.md), in the 8 scenes where two masks passed the gates the task object had
  /// fitness 0.55-0.93 / NCC 0.78-0.92 and the look-alike 0.64-1.0 / 0.37-0.59; 0.5 chose the
  /// look-alike twice (fitness margins 0.17 and 0.19), 1.0 never (smallest margin 0.06), 1.5
  /// never (smallest margin 0.19). Ignored when select_by_color is false.
  double candidate_color_weight = 1.5;
  /// Refuse the prior (the controller must not servo towards it) when the best hypothesis has
  ///  * fitness (fraction of demo points with a live point within icp_fine_correspondence_m)
  ///    below min_fitness (kLowFitness): in simulation the right pose scores 0.72-1.0 for turns
  ///    within ±60° (0.72 when the faces seen in the demo have half turned away), the box fitted
  ///    onto the mug 0.42-0.46, onto a thin bar 0.27;
  ///  * inlier RMSE above max_inlier_rmse_m (kHighRmse): 2.1-2.9 mm in simulation on a fully
  ///    visible box on the table; on the trial scenes (`odil bench stage1`, 54 scenes) right
  ///    poses measured median 2.8 mm, p90 3.8 mm, up to 5.6 mm on occluded or tilted views, and
  ///    wrong ones median 3.2 mm, p90 4.5 mm: the 7.5 mm correspondence gate caps a random fit
  ///    near 4.5 mm, so RMSE does not separate right from wrong and only catches a fit that is
  ///    worse than random; 4.5 mm refused 4 right priors (fitness and NCC do the separating);
  ///  * colour NCC below min_color_ncc (kColorMismatch), checked only when the demo object is
  ///    textured (a colour channel's std above 2 % of full scale): the right pose scores
  ///    0.79-0.93, the box on the mug 0.00-0.19. A wrong object of the right shape passes the
  ///    geometric gates; its texture does not.
  double min_fitness = 0.5;
  double max_inlier_rmse_m = 0.006;
  double min_color_ncc = 0.3;
  /// Occlusion-aware fitness. Fitness counts the demo points with a live point of the mask
  /// nearby, so a task object partly hidden behind an occluder, seen tilted (other faces), or
  /// split by the segmenter scores low in its right pose (lift_rack 6dof+: 0.29 at 8 mm / 1 deg
  /// from the truth). The best hypothesis is then also compared with the whole live depth image
  /// (render and compare): every demo point moved into the live view and projected; where the
  /// live depth is within depth_agreement_m of the point it agrees, where it is farther the
  /// camera sees through where the object should be (a conflict), where it is nearer something
  /// hides the point (not counted). Below min_fitness, the fitness gate still passes when
  /// fitness >= min_fitness_occluded, at least min_visible_fraction of the demo points were
  /// compared, and at least min_depth_agreement of those agree. A pose slid off the object or
  /// turned on it sees through it in many places; a look-alike of the same shape passes this
  /// test as it passes fitness, and the colour gate decides. false: fitness alone.
  bool occlusion_aware_fitness = true;
  double depth_agreement_m = 0.01;
  double min_depth_agreement = 0.9;
  double min_visible_fraction = 0.3;
  double min_fitness_occluded = 0.2;
  /// Two hypotheses whose refined poses differ by more than this rotation (rad) are "distinct";
  /// the best-scoring distinct rival is reported (flip diagnostics: a rival whose score is close
  /// to the best's means the pose could be flipped).
  double distinct_rotation_rad = 0.5;

  /// Throws std::invalid_argument naming the bad field.
  void Validate() const;
};

enum class RegistrationStatus {
  kOk,
  kInvalidInput,   ///< Malformed live frame, mask of the wrong type or size, other camera size.
  kEmptyMask,      ///< The live mask selects no pixel.
  kTooFewPoints,   ///< Fewer than min_points valid points in the live object cloud.
  kLowFitness,     ///< Best hypothesis below min_fitness: refuse the prior.
  kHighRmse,       ///< Best hypothesis above max_inlier_rmse_m: refuse the prior.
  kColorMismatch,  ///< Textured object, best hypothesis below min_color_ncc: refuse the prior.
};
const char* ToString(RegistrationStatus status);

enum class HypothesisSource {
  /// Fast Global Registration on FPFH matches, turned by yaw_step · 360° / yaw_hypotheses about
  /// the table normal; yaw_step ≥ yaw_hypotheses: turned by (yaw_step - yaw_hypotheses) steps
  /// about a support normal (the support sweep).
  kFgr,
  kRansac,      ///< RANSAC on FPFH matches (turned as kFgr).
  kTableSweep,  ///< Footprint centres aligned, turned by yaw_step · 360° / table_yaw_hypotheses.
  /// The table normal turned onto a support plane found around the live object, footprint
  /// centres aligned, turned by yaw_step · 360° / support_yaw_hypotheses about that normal.
  kSupportSweep,
};
const char* ToString(HypothesisSource source);

/// One refined hypothesis.
struct RegistrationHypothesis {
  HypothesisSource source = HypothesisSource::kFgr;
  int yaw_step = 0;       ///< k of the turn applied to the initial pose (see HypothesisSource).
  geometry::Pose dX_CgO;  ///< After ICP.
  double fitness = 0.0;
  double inlier_rmse_m = 0.0;
  double color_ncc = 0.0;        ///< Mean per-channel NCC over the correspondences, [-1, 1].
  double selection_score = 0.0;  ///< fitness + color_weight · color_ncc (see the options).
  double coarse_score = 0.0;     ///< The same score after the coarse pass.
};

struct RegistrationTimings {
  double preprocess_ms = 0.0;  ///< Lifting, downsampling, outlier removal, normals (live).
  double features_ms = 0.0;    ///< FPFH (live).
  double fgr_ms = 0.0;
  double ransac_ms = 0.0;
  double icp_ms = 0.0;  ///< All hypotheses' ICP and scoring.
  double total_ms = 0.0;
};

struct RegistrationResult {
  RegistrationStatus status = RegistrationStatus::kInvalidInput;
  std::string message;  ///< Why, when status != kOk.
  /// δT^O_Cg: maps demo-object points to live-object points in the global camera frame,
  /// p_live_Cg = dX_CgO * p_demo_Cg. The best hypothesis also when refused (kLowFitness,
  /// kHighRmse, kColorMismatch) for diagnostics; identity for the input failures. Use only if
  /// ok().
  geometry::Pose dX_CgO;
  double fitness = 0.0;        ///< Of the best hypothesis.
  double inlier_rmse_m = 0.0;  ///< Of the best hypothesis.
  double color_ncc = 0.0;      ///< Of the best hypothesis.
  /// The best hypothesis against the whole live depth image (see occlusion_aware_fitness):
  /// the share of the compared demo points that agree, and the share of demo points compared
  /// (not hidden, not off the image, live depth valid). 0 when occlusion_aware_fitness is off.
  double depth_agreement = 0.0;
  double visible_fraction = 0.0;
  int hypotheses_tried = 0;    ///< Initial poses given to ICP (global x yaw turns + sweep).
  int best_hypothesis = -1;    ///< Index into hypotheses.
  /// The best-scoring hypothesis whose pose differs from the chosen one by more than
  /// distinct_rotation_rad, -1 if none: a close rival means a flip was possible.
  int rival_hypothesis = -1;
  /// The refined hypotheses, best coarse score first (duplicates after the coarse pass and
  /// those outside refine_score_window dropped).
  std::vector<RegistrationHypothesis> hypotheses;
  /// Support planes found around the live object (unit normals in Cg, towards the camera)
  /// that fed the support sweep; empty when the object stands on the table.
  std::vector<Eigen::Vector3d> support_normals_Cg;
  int demo_points = 0;  ///< After downsampling.
  int live_points = 0;
  RegistrationTimings timings;
  bool ok() const { return status == RegistrationStatus::kOk; }
};

/// PPCR of the task object against the demo bottleneck image of the global camera.
class GlobalRegistration {
 public:
  /// Precomputes the demo object cloud (masked pixels of `demo`, camera frame Cg), its
  /// downsampling, normals and FPFH, and the table normal (dominant plane of the whole demo
  /// frame; without one the yaw hypotheses turn about the demo cloud's smallest principal axis).
  /// Throws std::invalid_argument if the options are invalid, the frame is malformed, the mask
  /// is not CV_8UC1 of the frame's size, or it selects fewer than min_points points.
  GlobalRegistration(const camera::RgbdFrame& demo, const cv::Mat& demo_mask,
                     GlobalRegistrationOptions options = {});
  ~GlobalRegistration();
  GlobalRegistration(GlobalRegistration&&) noexcept;
  GlobalRegistration& operator=(GlobalRegistration&&) noexcept;

  /// Estimates dX_CgO from the live frame of the same camera and the live object mask (e.g.
  /// from a Segmenter). Never throws for an expected failure: see RegistrationStatus.
  [[nodiscard]] RegistrationResult Register(const camera::RgbdFrame& live,
                                            const cv::Mat& live_mask) const;

  const GlobalRegistrationOptions& options() const;
  int demo_points() const;
  /// Whether the demo object has texture enough for the colour terms (see min_color_ncc).
  bool demo_textured() const;
  /// Unit normal of the demo table plane in Cg (pointing to the camera), the yaw axis.
  Eigen::Vector3d up_Cg() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One mask's registration in RegisterEachCandidate.
struct CandidateRegistration {
  int alternative = -1;  ///< -1: the segmentation's best mask; k: alternatives[k].
  double segmenter_score = 0.0;
  RegistrationResult result;
};

/// Registers the segmentation's best mask, then each of segmentation.alternatives, in that
/// order, and returns every result (accepted or refused). Empty when the segmentation has no
/// mask. RegisterCandidates chooses among them; the servo also ranks refused ones as tentative
/// priors for the wrist camera to verify (ThreeStageServoOptions::tentative_after_refusals).
[[nodiscard]] std::vector<CandidateRegistration> RegisterEachCandidate(
    const GlobalRegistration& registration, const camera::RgbdFrame& live,
    const SegmentationResult& segmentation);

/// The score that compares accepted results of different masks: fitness +
/// candidate_color_weight · NCC (fitness alone when select_by_color is false).
[[nodiscard]] double CandidateSelectionScore(const GlobalRegistrationOptions& options,
                                             const RegistrationResult& result);

/// Stage one with the candidates verified by registration: registers the segmentation's best
/// mask and each of segmentation.alternatives, and returns the accepted result with the best
/// selection score (fitness + candidate_color_weight · NCC). A look-alike
/// distractor (the task object's shape with another print) can outscore the task object in the
/// segmenter's colour histogram and size, and even pass the NCC gate (0.47 in simulation),
/// while the task object's texture lines up better (0.84). `*chosen` (optional) receives -1 for
/// the best mask, k for alternatives[k]. If every candidate is refused, returns the best mask's
/// result with the others' refusals appended to its message; a segmentation without a mask
/// gives kEmptyMask. Never throws for an expected failure.
[[nodiscard]] RegistrationResult RegisterCandidates(const GlobalRegistration& registration,
                                                    const camera::RgbdFrame& live,
                                                    const SegmentationResult& segmentation,
                                                    int* chosen = nullptr);

/// Eq. (2): the bottleneck prior from the global camera,
///   X_RBt = X_RCg · δT^O_Cg · X_RCg⁻¹ · X_RB,
/// with X_RCg the (imprecise) calibrated global-camera pose in the robot frame, dX_CgO the
/// object's pose change in Cg (RegistrationResult::dX_CgO) and X_RB the demo bottleneck pose.
/// The paper's x̂^B'_Cg is ToTranslationAxisAngle of the result.
geometry::Pose BottleneckPriorFromGlobal(const geometry::Pose& X_RCg, const geometry::Pose& dX_CgO,
                                         const geometry::Pose& X_RB);

}  // namespace odil::perception
