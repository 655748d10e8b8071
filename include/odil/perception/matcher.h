#pragma once
// Descriptor matching between two FeatureSets: the putative 2-D correspondences that stage two
// lifts to 3-D (paper Section III-D). The paper uses LightGlue, whose per-match confidences
// become the Kabsch weights; the learned LighterGlueMatcher and XFeatMnnMatcher (lighterglue.h,
// issue 8) implement the same interface and MakeMatcher builds them by name. The default here
// is the classical mutual-nearest-neighbour + Lowe ratio test.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "odil/perception/features.h"

namespace odil::perception {

/// One correspondence: keypoint index_a of the first set and index_b of the second.
struct Match {
  int index_a = -1;
  int index_b = -1;
  float score = 0.0f;  // Confidence in (0, 1], higher = more confident (Kabsch weight).
};

class Matcher {
 public:
  virtual ~Matcher() = default;
  virtual std::string name() const = 0;
  /// Correspondences between a and b, each keypoint used at most once, ordered by index_a.
  /// Empty if either set is empty (never an error). Throws std::invalid_argument if the
  /// descriptors of two non-empty sets differ in type or length (different extractors).
  virtual std::vector<perception::Match> Match(const FeatureSet& a, const FeatureSet& b) const = 0;
};

struct MatcherOptions {
  // Matcher (MakeMatcher): "mnn_ratio" (MutualRatioMatcher, the classical one, any descriptor),
  // or for XFeat features only: "xfeat_mnn" (XFeatMnnMatcher, XFeat's own cosine mutual NN) and
  // "lighterglue" (LighterGlueMatcher; needs weights_dir). See ValidateFeatureMatcherPair.
  std::string type = "mnn_ratio";
  // The user's directory holding lighterglue_L3.onnx. Required for "lighterglue", ignored
  // otherwise (never shipped nor downloaded; the CLI's --weights-dir).
  std::string weights_dir;
  // "lighterglue": drop matches whose assignment probability is at most this (LightGlue's
  // filter_threshold 0.1; LighterGlueOptions::min_score). The scores that remain, in (0.1, 1],
  // are stage two's Kabsch weights.
  double lighterglue_min_score = 0.1;
  // "xfeat_mnn": keep a mutual nearest neighbour only above this cosine similarity (the
  // authors' 0.82; XFeatMnnOptions::min_cossim).
  double xfeat_mnn_min_cossim = 0.82;
  // Lowe's ratio test: keep a's nearest neighbour in b only if d1 / d2 < ratio (d1, d2: distances
  // to the nearest and second-nearest descriptor of b). Lowe (2004) found 0.8 rejects 90% of the
  // wrong matches and 5% of the right ones for SIFT; the mutual check below removes many of the
  // remaining wrong ones, so 0.8 is kept. Lower is stricter.
  double ratio = 0.8;
  // Also require b's nearest neighbour in a to be the same keypoint (mutual nearest neighbours).
  bool mutual = true;
  // Exact brute force (cv::batchDistance, one distance matrix gives both directions) while
  // |a| * |b| is at most this; FLANN (approximate) above. The matrix costs 4 bytes per pair and
  // ~11 ns per SIFT pair on one core, so the default, 4M pairs (2000 x 2000), bounds it at 16 MB
  // and ~45 ms; stage two's sets (~500 each) stay well below.
  std::int64_t brute_force_max_pairs = 4'000'000;
  // FLANN for float descriptors: randomised KD-trees and the number of leaves checked per query
  // (more = closer to exact, slower). OpenCV's tutorial values.
  int flann_trees = 4;
  int flann_checks = 64;
  // FLANN LSH for binary descriptors (OpenCV's recommended 6 tables, 12-bit keys, probe level 1).
  int lsh_tables = 6;
  int lsh_key_size = 12;
  int lsh_multi_probe_level = 1;

  /// Throws std::invalid_argument naming the bad field (e.g. "MatcherOptions.ratio: ..."),
  /// including MatcherOptions.weights_dir when "lighterglue" has no directory or the file is
  /// missing.
  void Validate() const;
};

/// Whether `matcher` can match the descriptors `features` makes: "lighterglue" and "xfeat_mnn"
/// need type "xfeat" (LighterGlue was trained on XFeat's 64-D descriptors; XFeat's MNN
/// thresholds a cosine that only unit descriptors give), while "mnn_ratio" (L2 / Hamming + the
/// ratio test) works with every extractor, XFeat included. Throws std::invalid_argument naming
/// both fields for a pair that does not fit. Each options struct's own Validate() is separate;
/// a stage's options should call this too (a mismatched pair otherwise fails at the first
/// Match, with the matcher's message).
void ValidateFeatureMatcherPair(const FeatureOptions& features, const MatcherOptions& matcher);

/// Mutual nearest neighbours + Lowe ratio test, L2 for float descriptors, Hamming for binary.
///
/// Score: with r = d1 / d2 the ratio of a match that passed (r < ratio), score = 1 - r / ratio,
/// which is 1 for an unambiguous match (d1 = 0 or d2 >> d1) and tends to 0 at the ratio
/// threshold; floored at 1e-6 so it stays in (0, 1]. A match needs a second neighbour, so b must
/// have at least 2 keypoints (with LSH, which may find fewer than 2 candidates, such a query is
/// dropped). d1 = d2 (including two identical descriptors in b) is ambiguous and dropped.
class MutualRatioMatcher final : public Matcher {
 public:
  /// Throws std::invalid_argument if options are invalid.
  explicit MutualRatioMatcher(const MatcherOptions& options = {});
  std::string name() const override { return "mnn_ratio"; }
  std::vector<perception::Match> Match(const FeatureSet& a, const FeatureSet& b) const override;
  const MatcherOptions& options() const { return options_; }

  /// Forces one search method regardless of brute_force_max_pairs (for tests and benchmarks).
  enum class Method { kAuto, kBruteForce, kFlann };
  std::vector<perception::Match> MatchWith(const FeatureSet& a, const FeatureSet& b,
                                           Method method) const;

 private:
  MatcherOptions options_;
};

/// The matcher options.type names ("lighterglue" / "xfeat_mnn": MakeLearnedMatcher with
/// LighterGlueOptionsFrom / XFeatMnnOptionsFrom(options), xfeat_pipeline.h). Throws
/// std::invalid_argument for an unknown type, invalid options, or a missing / wrong weights file
/// (naming it).
std::unique_ptr<Matcher> MakeMatcher(const MatcherOptions& options = {});

}  // namespace odil::perception
