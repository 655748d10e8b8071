#pragma once
// Factories for the learned features and matchers (issue 8), so that stage two and three and
// the benchmarks can pick them by name. Both estimators take them through their constructors:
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

/// Throws std::invalid_argument for an unknown kind (listing the known ones) or missing /
/// invalid weights (naming the file).
std::unique_ptr<FeatureExtractor> MakeLearnedExtractor(const std::string& kind,
                                                       const std::string& weights_dir,
                                                       const XFeatOptions& options = {});
std::unique_ptr<Matcher> MakeLearnedMatcher(const std::string& kind, const std::string& weights_dir,
                                            const LighterGlueOptions& lighterglue = {},
                                            const XFeatMnnOptions& mnn = {});

}  // namespace odil::perception
