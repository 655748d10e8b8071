#include "odil/perception/xfeat_pipeline.h"

#include <stdexcept>

namespace odil::perception {
namespace {

std::string Join(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

}  // namespace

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
  if (kind == "xfeat_mnn") return std::make_unique<XFeatMnnMatcher>(mnn);
  throw std::invalid_argument("unknown learned matcher '" + kind +
                              "' (known: " + Join(LearnedMatcherKinds()) + ")");
}

}  // namespace odil::perception
