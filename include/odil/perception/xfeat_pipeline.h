#pragma once
// Factories for the learned features and matchers (issue 8), so that stage two and three and
// the benchmarks can pick them by name. The usual way in is through the options: with
// FeatureOptions{type = "xfeat", weights_dir} and MatcherOptions{type = "lighterglue" or
// "xfeat_mnn", weights_dir}, MakeFeatureExtractor / MakeMatcher (and so WristPoseEstimator,
// HomographyEstimator and the servo built from their options) call the factories below with
// the options mapped by XFeatOptionsFrom / LighterGlueOptionsFrom / XFeatMnnOptionsFrom. Both
// estimators also take them through their constructors:
//
//   auto extractor = perception::MakeLearnedExtractor("xfeat", weights_dir);
//   auto matcher = perception::MakeLearnedMatcher("lighterglue", weights_dir);
//   perception::WristPoseEstimator stage2(bottleneck, mask, options, std::move(extractor),
//                                         std::move(matcher));
//
// The weights are never part of the repository nor downloaded: `weights_dir` is the user's
// directory holding xfeat_backbone_640x640.onnx and lighterglue_L3.onnx (the CLI's
// --weights-dir). A missing or wrong file is a std::invalid_argument naming it.

#include <memory>
#include <string>
#include <vector>

#include "odil/perception/features.h"
#include "odil/perception/lighterglue.h"
#include "odil/perception/matcher.h"
#include "odil/perception/xfeat.h"

namespace odil::perception {

/// Extractor kinds: "xfeat".
std::vector<std::string> LearnedExtractorKinds();
/// Matcher kinds: "xfeat_mnn" (mutual NN, cosine > 0.82; needs no weights) and "lighterglue".
std::vector<std::string> LearnedMatcherKinds();

/// The XFeat options a FeatureOptions of type "xfeat" stands for: top_k = max_features,
/// detection_threshold = xfeat_detection_threshold, input_scale = xfeat_input_scale, and the
/// crop context the larger of context_margin_px and the backbone's reach (3 cells = 24 network
/// pixels, so 32 px at scale 0.75) in image pixels. Does not validate.
XFeatOptions XFeatOptionsFrom(const FeatureOptions& options);
/// LighterGlueOptions{min_score = lighterglue_min_score}; XFeatMnnOptions{min_cossim =
/// xfeat_mnn_min_cossim}. Do not validate.
LighterGlueOptions LighterGlueOptionsFrom(const MatcherOptions& options);
XFeatMnnOptions XFeatMnnOptionsFrom(const MatcherOptions& options);

/// Throws std::invalid_argument for an unknown kind (listing the known ones) or missing /
/// invalid weights (naming the file). Both matchers refuse (std::invalid_argument from Match)
/// descriptors that are not XFeat's N x 64 CV_32F, so a mismatched extractor fails loudly
/// instead of thresholding meaningless similarities.
std::unique_ptr<FeatureExtractor> MakeLearnedExtractor(const std::string& kind,
                                                       const std::string& weights_dir,
                                                       const XFeatOptions& options = {});
std::unique_ptr<Matcher> MakeLearnedMatcher(const std::string& kind, const std::string& weights_dir,
                                            const LighterGlueOptions& lighterglue = {},
                                            const XFeatMnnOptions& mnn = {});

}  // namespace odil::perception
