#include "odil/perception/xfeat_pipeline.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace odil::perception {
namespace {

std::string Join(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

// The backbone's reach past a keypoint's cell: ~3 cells of 8 network pixels (XFeatOptions).
constexpr double kXFeatReachNetworkPx = 24.0;
// XFeat's descriptor width (the backbone's 64 descriptor channels).
constexpr int kXFeatDescriptorDim = 64;

// XFeatMnnMatcher accepts any equal-width float descriptors, but its cosine threshold means
// something only for XFeat's unit 64-D ones (SIFT's are scaled to norm ~512, so every mutual
// pair would pass with score 1). This refuses other descriptors, as LighterGlueMatcher does.
class XFeatDescriptorsOnly final : public Matcher {
 public:
  explicit XFeatDescriptorsOnly(std::unique_ptr<Matcher> inner) : inner_(std::move(inner)) {}
  std::string name() const override { return inner_->name(); }
  std::vector<perception::Match> Match(const FeatureSet& a, const FeatureSet& b) const override {
    if (a.empty() || b.empty()) return {};  // Matcher's contract: nothing to match, no error.
    for (const FeatureSet* set : {&a, &b}) {
      if (set->descriptors.type() != CV_32F || set->descriptors.cols != kXFeatDescriptorDim) {
        throw std::invalid_argument(name() +
                                    ": descriptors must be N x 64 CV_32F (XFeat features), got " +
                                    std::to_string(set->descriptors.cols) + "-D of OpenCV type " +
                                    std::to_string(set->descriptors.type()));
      }
    }
    return inner_->Match(a, b);
  }

 private:
  std::unique_ptr<Matcher> inner_;
};

}  // namespace

XFeatOptions XFeatOptionsFrom(const FeatureOptions& options) {
  XFeatOptions x;
  x.detection.top_k = options.max_features;
  x.detection.detection_threshold = options.xfeat_detection_threshold;
  x.input_scale = options.xfeat_input_scale;
  const int reach_px =
      options.xfeat_input_scale > 0.0
          ? static_cast<int>(std::ceil(kXFeatReachNetworkPx / options.xfeat_input_scale))
          : 0;  // Invalid scale: XFeatOptions::Validate reports it.
  x.context_margin_px = std::max(options.context_margin_px, reach_px);
  return x;
}

LighterGlueOptions LighterGlueOptionsFrom(const MatcherOptions& options) {
  LighterGlueOptions o;
  o.min_score = options.lighterglue_min_score;
  return o;
}

XFeatMnnOptions XFeatMnnOptionsFrom(const MatcherOptions& options) {
  XFeatMnnOptions o;
  o.min_cossim = options.xfeat_mnn_min_cossim;
  return o;
}

std::vector<std::string> LearnedExtractorKinds() { return {"xfeat"}; }
std::vector<std::string> LearnedMatcherKinds() { return {"xfeat_mnn", "lighterglue"}; }

std::unique_ptr<FeatureExtractor> MakeLearnedExtractor(const std::string& kind,
                                                       const std::string& weights_dir,
                                                       const XFeatOptions& options) {
  if (kind == "xfeat") return LoadXFeat(weights_dir, options);
  throw std::invalid_argument("unknown learned extractor '" + kind +
                              "' (known: " + Join(LearnedExtractorKinds()) + ")");
}

std::unique_ptr<Matcher> MakeLearnedMatcher(const std::string& kind, const std::string& weights_dir,
                                            const LighterGlueOptions& lighterglue,
                                            const XFeatMnnOptions& mnn) {
  if (kind == "lighterglue") return LoadLighterGlue(weights_dir, lighterglue);
  if (kind == "xfeat_mnn") {
    return std::make_unique<XFeatDescriptorsOnly>(std::make_unique<XFeatMnnMatcher>(mnn));
  }
  throw std::invalid_argument("unknown learned matcher '" + kind +
                              "' (known: " + Join(LearnedMatcherKinds()) + ")");
}

}  // namespace odil::perception
