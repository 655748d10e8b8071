#pragma once
// Baseline "DINOBot" of the paper's Table II (Di Palo & Johns 2024, Section IV-B), wrist camera
// only, started ~10 cm above the bottleneck as the paper did for the baselines. The original:
// DINO-ViT features are extracted densely on the bottleneck and the live wrist images, the
// mutual nearest neighbours ("best buddies") between the two are ranked and the best few dozen
// kept, lifted to 3-D with depth and aligned by SVD (Kabsch, no RANSAC, no weights); the
// end-effector is moved by the estimated transform and the loop repeats until the motion is
// small. Here:
//   * DINO's weights cannot be obtained, so the dense descriptor is upright SIFT computed on a
//     regular grid (OpenCV's SIFT descriptor at given keypoints of a fixed size and angle 0):
//     like a ViT patch token it describes a fixed-size patch at every grid cell, with no
//     detector, no scale selection and no rotation invariance (DINO's tokens are not rotation
//     invariant either). docs/baselines.md has the measurements behind the choice.
//   * Everything else is kept: mutual nearest neighbours only (no ratio test), the
//     num_correspondences best by descriptor distance, unweighted Kabsch (no outlier model),
//     iterated. The EE moves a fraction of the estimated transform per 10 Hz period (a
//     proportional law on the estimate, with ODIL's speed limits) instead of a full open-loop
//     move per iteration, so that it runs in the same loop as every other method.
//
// Phases in StepRecord::stage: kStage1 while aligning, then kConverged / kFailed.

#include <Eigen/Core>
#include <deque>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <optional>
#include <string>
#include <vector>

#include "odil/kinematics/arm_model.h"
#include "odil/kinematics/differential_ik.h"
#include "odil/perception/wrist_pose_estimator.h"
#include "odil/servo/three_stage_servo.h"
#include "odil/servo/visual_servo.h"

namespace odil::servo {

struct DinoBotServoOptions {
  /// 4-DoF (x, y, z, yaw; tilt held at the demo bottleneck's) or 6-DoF, as ODIL's option.
  bool six_dof = false;
  double control_period_s = 0.1;  ///< The paper's 10 Hz.

  // --- Dense descriptors (the DINO replacement) ---
  /// Both images are described at this scale (cv::resize, area averaging), as DINOBot feeds
  /// DINO a downsampled image (ViT input ~224 px): 0.5 gives 424 x 240.
  double image_scale = 0.5;
  /// Grid spacing (px of the scaled image) in both images: 6 px at 0.5 is a cell every 12
  /// full-resolution px, ~2800 cells on the live frame and ~500 on the object at the
  /// bottleneck, as many as DINO ViT-S/8 tokens on a 224-px crop (28 x 28 = 784) to a few
  /// times more. The mutual-NN search (1.4M pairs) then costs ~15 ms; at 8 full-res px
  /// (6300 cells) a step took 0.6-0.8 s. Correspondences are quantised to the grid (DINO's
  /// patch grid has the same limitation).
  int grid_stride_px = 6;
  /// OpenCV SIFT keypoint size (px of the scaled image): the descriptor's 4x4 cells are
  /// 1.5·size wide, so 6 px describes a 36 x 36 px patch (72 full-res px, ~4 cm of the box at
  /// 0.3 m). A ViT token sees the whole image; a 30-px patch (size 5 at full resolution) was
  /// not distinctive enough on the box's texture: the 40 best mutual neighbours then held
  /// enough wrong pairs to swing the estimate by centimetres and radians between frames.
  double descriptor_size_px = 6.0;

  // --- Correspondences and alignment ---
  /// Keep this many mutual nearest neighbours with valid depth, smallest descriptor distance
  /// first ("a few dozen"; DINOBot keeps the top-k best buddies). Fewer than
  /// min_correspondences: the frame is unusable and the arm holds still.
  int num_correspondences = 40;
  int min_correspondences = 10;
  /// Depth validity for lifting (perception::LiftKeypoint; only its depth fields are used:
  /// range 0.07-1.0 m, no depth edge in the 3x3 neighbourhood).
  perception::WristPoseEstimatorOptions lifting;

  // --- Motion ---
  /// Fraction of the estimated transform commanded per period (the decoupled P-law with gain
  /// step_fraction / control_period_s): 0.3 per step (3/s) reaches the estimate in ~1 s when
  /// unsaturated while averaging the per-frame noise of the top-k alignment over ~3 frames.
  double step_fraction = 0.3;
  double max_speed_m_s = 0.12;     ///< ODIL's TCP limits (ThreeStageServoOptions).
  double max_angular_rad_s = 0.6;

  // --- Convergence and failure ---
  /// Converged when the estimated remaining motion (Eq. 3's X_RBt against the TCP) is below
  /// these for converge_window consecutive frames. The per-frame estimate scatters by ~1-2 mm
  /// / ~0.3° near the goal; 3 mm / 0.8° with 3 frames stops once the estimate, not the noise,
  /// is small (DINOBot's own stopping rule is a threshold on the estimated transform).
  double converged_m = 0.003;
  double converged_rad = 0.014;
  int converge_window = 3;
  /// Frames in a row without enough correspondences (the arm holds still meanwhile) before
  /// failing with "lost".
  int max_lost_steps = 30;
  double timeout_s = 60.0;

  kinematics::DifferentialIkOptions ik;

  /// Throws std::invalid_argument naming the bad field ("DinoBotServoOptions.<field>").
  void Validate() const;
};

/// A dense descriptor set: grid pixels (u, v) (full resolution) and one CV_32F row each.
struct DenseDescriptors {
  std::vector<cv::Point2f> pixels;
  cv::Mat descriptors;
};

/// Upright SIFT descriptors at every grid point (spacing stride_px, starting stride_px / 2 from
/// the top-left corner) where `mask` is nonzero (empty mask: everywhere). `gray` CV_8UC1.
/// Checked: stride_px >= 1, size_px > 0, mask empty or CV_8UC1 of gray's size.
DenseDescriptors ComputeDenseSift(const cv::Mat& gray, const cv::Mat& mask, int stride_px,
                                  double size_px);

/// One mutual nearest neighbour: row a of the first set, row b of the second, L2 distance.
struct DescriptorPair {
  int index_a = -1;
  int index_b = -1;
  float distance = 0.0f;
};

/// Mutual nearest neighbours (L2) between the rows of two CV_32F descriptor matrices of equal
/// width, ordered by index_a; exact ties for the nearest are dropped (ambiguous). Empty if
/// either is empty. Checked: same type CV_32F and width.
std::vector<DescriptorPair> MutualNearestNeighbours(const cv::Mat& a, const cv::Mat& b);

/// One lifted correspondence: p_CwB in the bottleneck camera, p_Cw in the live camera.
struct LiftedPair {
  Eigen::Vector3d p_CwB;
  Eigen::Vector3d p_Cw;
  float distance = 0.0f;
};

/// DINOBot's alignment: the num_best pairs of smallest descriptor distance, unweighted Kabsch
/// (geometry::WeightedKabsch, unit weights, no outlier rejection), giving δ = X_CwCwB
/// (p_Cw = δ p_CwB). `pairs` is reordered. nullopt if fewer than 3 pairs or Kabsch is
/// degenerate. Checked: num_best >= 3.
[[nodiscard]] std::optional<geometry::Pose> AlignBestPairs(std::vector<LiftedPair>* pairs,
                                                           int num_best);

class DinoBotServo final : public VisualServo {
 public:
  /// Computes the bottleneck's dense descriptors inside the wrist mask and lifts them. Throws
  /// std::invalid_argument for invalid options, a model of another arm, a malformed wrist frame
  /// or mask, or a mask with fewer than min_correspondences liftable grid cells.
  DinoBotServo(BottleneckViews views, const kinematics::ArmModel& servo_arm_model,
               DinoBotServoOptions options = {});

  std::string name() const override { return "dinobot"; }
  bool WantsGlobalFrame(double) const override { return false; }
  bool WantsWristFrame() const override { return !done(); }
  StepRecord Step(const StepInputs& inputs) override;
  Stage stage() const override { return stage_; }
  const std::string& failure_reason() const override { return failure_reason_; }
  /// The TCP pose at convergence (as ODIL: the pose that aligns the wrist images).
  std::optional<geometry::Pose> X_RBt() const override { return X_RBt_final_; }
  const DinoBotServoOptions& options() const { return options_; }
  /// Bottleneck grid cells inside the mask with valid depth.
  int num_bottleneck_cells() const { return static_cast<int>(p_CwB_.size()); }

 private:
  void Fail(const std::string& why, StepRecord* record);

  BottleneckViews views_;
  kinematics::ArmModel model_;
  DinoBotServoOptions options_;
  kinematics::DifferentialIk ik_;
  cv::Mat bottleneck_descriptors_;
  std::vector<Eigen::Vector3d> p_CwB_;  ///< Parallel to bottleneck_descriptors_ rows.
  std::vector<cv::Point2f> bottleneck_px_;  ///< The same cells' full-resolution pixels.

  Stage stage_ = Stage::kStage1;
  std::string failure_reason_;
  std::optional<geometry::Pose> X_RBt_final_;
  double t_start_s_ = -1.0;
  int small_steps_ = 0;
  int lost_steps_ = 0;
};

}  // namespace odil::servo
