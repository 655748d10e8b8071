#pragma once
// LighterGlue, XFeat's small LightGlue (Lindenberger et al., "LightGlue: Local Feature Matching
// at Light Speed", ICCV 2023), run natively with Eigen from the weights in the user's
// lighterglue_L3.onnx (issue 8): the paper's stage-two matcher, whose per-match confidences
// become the Kabsch weights. Also XFeatMnnMatcher, XFeat's own mutual-nearest-neighbour matcher.
//
// The network, as the ONNX graph computes it (docs/learned-matcher.md has the walk-through):
//   * input projection of the 64-D XFeat descriptors to d = 96;
//   * rotary positional encoding from normalized keypoints p (LightGlue's convention:
//     p = (kpt - size / 2) / (max(size) / 2)): angles θ = p Wr (48 frequencies, learned), each
//     (q, k) component pair (2i, 2i+1) rotated by θ_i, so attention depends on p_j - p_i only;
//   * 3 layers of self-attention (per image, one head of 96) then cross-attention (between the
//     images, shared q/k projection, bidirectional); each message goes through
//     x + MLP([x, message]) with MLP = Linear(192) -> LayerNorm -> GELU -> Linear(96);
//   * the assignment: S_ij = <P x0_i, P x1_j> / sqrt(d), matchability σ_i = sigmoid(w·x_i + b),
//     log P_ij = log_softmax_j(S)_ij + log_softmax_i(S)_ij + log σ0_i + log σ1_j ("double
//     softmax" with matchability in place of SuperGlue's dustbin);
//   * mutual argmax of log P; the match's score is P_ij in (0, 1].
// The export keeps only the first 3 of the 6 trained layers and the 3rd layer's assignment head
// (LightGlue is trained with a head after every layer for its early exit), and drops LightGlue's
// adaptive depth/width and its 0.1 filter threshold; min_score puts the threshold back.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "odil/perception/matcher.h"

namespace odil::perception {

inline constexpr const char* kLighterGlueFile = "lighterglue_L3.onnx";

using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct LighterGlueOptions {
  // Matches whose assignment probability is at most this are dropped: LightGlue's default
  // filter_threshold 0.1. 0 keeps every mutual best match (what the ONNX export returns).
  double min_score = 0.1;
  /// Throws std::invalid_argument naming the bad field.
  void Validate() const;
};

/// Time of the last Match call's parts (ms, wall clock), for benchmarks.
struct LighterGlueTiming {
  double encoding_ms = 0.0;    // Input projection + positional encoding.
  double layers_ms = 0.0;      // Self + cross attention layers.
  double assignment_ms = 0.0;  // Similarity, double softmax, matchability, mutual check.
};

/// Weights are immutable after loading; Match records last_timing(), so one instance must not
/// be used from two threads at once (use one per thread, as with the extractors).
class LighterGlueMatcher final : public Matcher {
 public:
  /// Loads `<weights_dir>/lighterglue_L3.onnx` (weights from its initializers; the graph is
  /// checked to be the architecture above). Throws std::invalid_argument naming the file if it
  /// is missing, not an ONNX model, or not LighterGlue (missing tensors, wrong shapes), or for
  /// invalid options.
  explicit LighterGlueMatcher(const std::string& weights_dir,
                              const LighterGlueOptions& options = {});
  ~LighterGlueMatcher() override;

  std::string name() const override { return "lighterglue"; }
  /// Matches with score > min_score, ordered by index_a. Keypoints are normalized with each
  /// set's image_size (a set's keypoints and its size must be in the same pixels, as
  /// FeatureSet says). Throws std::invalid_argument unless both descriptor sets are N x 64
  /// CV_32F (XFeat's).
  std::vector<perception::Match> Match(const FeatureSet& a, const FeatureSet& b) const override;

  /// The network on normalized keypoints (N x 2) and descriptors (N x 64): every mutual best
  /// match with its probability, ordered by index_a, before min_score. For tests and the ONNX
  /// reference comparison. Checked: shapes.
  std::vector<perception::Match> MatchNormalized(const RowMatrixXf& kpts0, const RowMatrixXf& desc0,
                                                 const RowMatrixXf& kpts1,
                                                 const RowMatrixXf& desc1) const;

  /// LightGlue's keypoint normalization: (p - size / 2) / (max(width, height) / 2).
  static RowMatrixXf NormalizeKeypoints(const std::vector<cv::KeyPoint>& keypoints,
                                        const cv::Size& image_size);

  const LighterGlueOptions& options() const { return options_; }
  const LighterGlueTiming& last_timing() const { return timing_; }
  int num_layers() const;

 private:
  struct Weights;
  LighterGlueOptions options_;
  std::unique_ptr<const Weights> weights_;
  mutable LighterGlueTiming timing_;  // Diagnostics only; Match is otherwise stateless.
};

std::unique_ptr<LighterGlueMatcher> LoadLighterGlue(const std::string& weights_dir,
                                                    const LighterGlueOptions& options = {});

struct XFeatMnnOptions {
  // Keep a mutual nearest neighbour only if its cosine similarity exceeds this: the authors'
  // XFeat.match default 0.82 (XFeat descriptors are unit vectors; a wrong match's best
  // similarity is mostly below it). -1 keeps every mutual pair.
  double min_cossim = 0.82;
  /// Throws std::invalid_argument naming the bad field.
  void Validate() const;
};

/// Mutual nearest neighbours by cosine similarity (dot product of the unit XFeat descriptors),
/// XFeat's own matcher. Score = (c - c_min) / (1 - c_min) for similarity c and c_min =
/// max(min_cossim, 0), clamped to [1e-6, 1]: 1 for identical descriptors, -> 0 at the threshold.
class XFeatMnnMatcher final : public Matcher {
 public:
  explicit XFeatMnnMatcher(const XFeatMnnOptions& options = {});
  std::string name() const override { return "xfeat_mnn"; }
  /// Throws std::invalid_argument unless both descriptor sets are CV_32F of equal width.
  std::vector<perception::Match> Match(const FeatureSet& a, const FeatureSet& b) const override;

 private:
  XFeatMnnOptions options_;
};

}  // namespace odil::perception
