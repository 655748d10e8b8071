#include "odil/perception/matcher.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <opencv2/flann.hpp>
#include <sstream>
#include <stdexcept>

#include "odil/config/user_path.h"
#include "odil/perception/lighterglue.h"
#include "odil/perception/xfeat_pipeline.h"

namespace odil::perception {
namespace {

[[noreturn]] void Throw(const char* field, const std::string& expected, double got) {
  std::ostringstream os;
  os << "MatcherOptions." << field << ": expected " << expected << ", got " << got;
  throw std::invalid_argument(os.str());
}

constexpr float kMinScore = 1e-6f;

// Score of a match that passed the ratio test (ratio_ab < max_ratio); see MutualRatioMatcher.
float ScoreFromRatio(double ratio_ab, double max_ratio) {
  return std::max(kMinScore, static_cast<float>(1.0 - ratio_ab / max_ratio));
}

void CheckCompatible(const FeatureSet& a, const FeatureSet& b) {
  for (const FeatureSet* s : {&a, &b}) {
    if (s->descriptors.rows != static_cast<int>(s->keypoints.size())) {
      throw std::invalid_argument("Matcher: a FeatureSet has " +
                                  std::to_string(s->descriptors.rows) + " descriptor rows for " +
                                  std::to_string(s->keypoints.size()) + " keypoints");
    }
    if (s->empty()) continue;
    if (s->descriptors.channels() != 1 ||
        (s->descriptors.depth() != CV_32F && s->descriptors.depth() != CV_8U)) {
      throw std::invalid_argument("Matcher: descriptors must be CV_32F or CV_8U, one channel");
    }
  }
  // An empty set (nothing detected) is compatible with anything: it just matches nothing.
  if (a.empty() || b.empty()) return;
  if (a.descriptors.type() != b.descriptors.type() || a.descriptors.cols != b.descriptors.cols) {
    throw std::invalid_argument(
        "Matcher: the two FeatureSets have different descriptor types or lengths (features from "
        "different extractors?)");
  }
}

// Nearest and second-nearest of every row of D, and the nearest row of every column. T is
// float (squared L2) or int (Hamming).
template <typename T>
void ScanDistances(const cv::Mat& D, std::vector<int>& best_j, std::vector<double>& d1,
                   std::vector<double>& d2, std::vector<int>& col_best_i) {
  const int na = D.rows, nb = D.cols;
  best_j.assign(static_cast<std::size_t>(na), -1);
  d1.assign(static_cast<std::size_t>(na), 0.0);
  d2.assign(static_cast<std::size_t>(na), 0.0);
  col_best_i.assign(static_cast<std::size_t>(nb), -1);
  std::vector<T> col_best_d(static_cast<std::size_t>(nb), std::numeric_limits<T>::max());
  for (int i = 0; i < na; ++i) {
    const T* row = D.ptr<T>(i);
    T first = std::numeric_limits<T>::max(), second = first;
    int arg = -1;
    for (int j = 0; j < nb; ++j) {
      const T d = row[j];
      if (d < first) {
        second = first;
        first = d;
        arg = j;
      } else if (d < second) {
        second = d;
      }
      T& col = col_best_d[static_cast<std::size_t>(j)];
      if (d < col) {
        col = d;
        col_best_i[static_cast<std::size_t>(j)] = i;
      }
    }
    best_j[static_cast<std::size_t>(i)] = arg;
    d1[static_cast<std::size_t>(i)] = static_cast<double>(first);
    d2[static_cast<std::size_t>(i)] = static_cast<double>(second);
  }
}

// Exact search: the full distance matrix gives a -> b (two nearest) and b -> a (nearest) at once.
std::vector<Match> BruteForce(const FeatureSet& a, const FeatureSet& b, double max_ratio,
                              bool mutual) {
  const bool binary = a.descriptors.depth() == CV_8U;
  // Reused between calls on the same thread: the matrix is the one sizeable allocation here.
  thread_local cv::Mat D;
  // Float: squared L2 (ratio of distances = sqrt of the ratio of squares). Binary: Hamming.
  cv::batchDistance(a.descriptors, b.descriptors, D, binary ? CV_32S : CV_32F, cv::noArray(),
                    binary ? cv::NORM_HAMMING : cv::NORM_L2SQR);
  std::vector<int> best_j, col_best_i;
  std::vector<double> d1, d2;
  if (binary) {
    ScanDistances<int>(D, best_j, d1, d2, col_best_i);
  } else {
    ScanDistances<float>(D, best_j, d1, d2, col_best_i);
  }
  std::vector<Match> matches;
  for (int i = 0; i < D.rows; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    const int j = best_j[k];
    if (j < 0 || !(d2[k] > 0.0)) continue;
    // Squared L2 can come out slightly negative from cancellation.
    const double r = binary ? d1[k] / d2[k] : std::sqrt(std::max(0.0, d1[k]) / d2[k]);
    if (!(r < max_ratio)) continue;
    if (mutual && col_best_i[static_cast<std::size_t>(j)] != i) continue;
    matches.push_back({i, j, ScoreFromRatio(r, max_ratio)});
  }
  return matches;
}

std::vector<Match> Flann(const FeatureSet& a, const FeatureSet& b, const MatcherOptions& o) {
  const bool binary = a.descriptors.depth() == CV_8U;
  auto make = [&]() {
    cv::Ptr<cv::flann::IndexParams> index;
    if (binary) {
      index = cv::makePtr<cv::flann::LshIndexParams>(o.lsh_tables, o.lsh_key_size,
                                                     o.lsh_multi_probe_level);
    } else {
      index = cv::makePtr<cv::flann::KDTreeIndexParams>(o.flann_trees);
    }
    return cv::FlannBasedMatcher(index, cv::makePtr<cv::flann::SearchParams>(o.flann_checks));
  };
  std::vector<std::vector<cv::DMatch>> ab, ba;
  make().knnMatch(a.descriptors, b.descriptors, ab, 2);
  if (o.mutual) make().knnMatch(b.descriptors, a.descriptors, ba, 1);
  std::vector<Match> matches;
  for (const auto& knn : ab) {
    if (knn.size() < 2) continue;
    const cv::DMatch& m1 = knn[0];
    const double second = knn[1].distance;
    if (!(second > 0.0)) continue;
    const double r = m1.distance / second;
    if (!(r < o.ratio)) continue;
    if (o.mutual) {
      const auto& back = ba[static_cast<std::size_t>(m1.trainIdx)];
      if (back.empty() || back[0].trainIdx != m1.queryIdx) continue;
    }
    matches.push_back({m1.queryIdx, m1.trainIdx, ScoreFromRatio(r, o.ratio)});
  }
  std::sort(matches.begin(), matches.end(),
            [](const Match& x, const Match& y) { return x.index_a < y.index_a; });
  return matches;
}

}  // namespace

void MatcherOptions::Validate() const {
  if (type != "mnn_ratio" && type != "xfeat_mnn" && type != "lighterglue") {
    throw std::invalid_argument(
        "MatcherOptions.type: expected \"mnn_ratio\", \"xfeat_mnn\" or \"lighterglue\", got \"" +
        type + "\"");
  }
  if (type == "lighterglue") {
    // Checked here, not only by the loader, so that a stage's options fail at load time with
    // the field to fix.
    if (weights_dir.empty()) {
      throw std::invalid_argument(
          "MatcherOptions.weights_dir: type \"lighterglue\" needs the directory holding " +
          std::string(kLighterGlueFile) + " (the user's weights; none are shipped)");
    }
    const std::filesystem::path file = std::filesystem::path(weights_dir) / kLighterGlueFile;
    // The non-throwing check: a name too long for the system is an answer, not an exception.
    const std::string problem = config::RegularFileProblem(file);
    if (!problem.empty()) {
      throw std::invalid_argument(
          "MatcherOptions.weights_dir: " + config::ShownText(file.string()) + " " + problem +
          " (type \"lighterglue\")");
    }
  }
  if (!(lighterglue_min_score >= 0.0 && lighterglue_min_score < 1.0)) {
    Throw("lighterglue_min_score", "in [0, 1)", lighterglue_min_score);
  }
  if (!(xfeat_mnn_min_cossim >= -1.0 && xfeat_mnn_min_cossim < 1.0)) {
    Throw("xfeat_mnn_min_cossim", "in [-1, 1)", xfeat_mnn_min_cossim);
  }
  if (!(ratio > 0.0 && ratio <= 1.0)) Throw("ratio", "in (0, 1]", ratio);
  if (brute_force_max_pairs < 0) Throw("brute_force_max_pairs", ">= 0", brute_force_max_pairs);
  if (flann_trees < 1) Throw("flann_trees", ">= 1", flann_trees);
  if (flann_checks < 1) Throw("flann_checks", ">= 1", flann_checks);
  if (lsh_tables < 1) Throw("lsh_tables", ">= 1", lsh_tables);
  if (lsh_key_size < 1 || lsh_key_size > 32) Throw("lsh_key_size", "in [1, 32] bits", lsh_key_size);
  if (lsh_multi_probe_level < 0) Throw("lsh_multi_probe_level", ">= 0", lsh_multi_probe_level);
}

MutualRatioMatcher::MutualRatioMatcher(const MatcherOptions& options) : options_(options) {
  options_.Validate();
  // Options naming a learned matcher must not silently give this one (MakeMatcher dispatches).
  if (options_.type != "mnn_ratio") {
    throw std::invalid_argument("MatcherOptions.type: MutualRatioMatcher is \"mnn_ratio\", got \"" +
                                options_.type + "\" (use MakeMatcher)");
  }
}

std::vector<Match> MutualRatioMatcher::Match(const FeatureSet& a, const FeatureSet& b) const {
  return MatchWith(a, b, Method::kAuto);
}

std::vector<Match> MutualRatioMatcher::MatchWith(const FeatureSet& a, const FeatureSet& b,
                                                 Method method) const {
  CheckCompatible(a, b);
  if (a.empty() || b.size() < 2) return {};
  if (method == Method::kAuto) {
    const std::int64_t pairs =
        static_cast<std::int64_t>(a.size()) * static_cast<std::int64_t>(b.size());
    method = pairs <= options_.brute_force_max_pairs ? Method::kBruteForce : Method::kFlann;
  }
  if (method == Method::kBruteForce) return BruteForce(a, b, options_.ratio, options_.mutual);
  return Flann(a, b, options_);
}

void ValidateFeatureMatcherPair(const FeatureOptions& features, const MatcherOptions& matcher) {
  if (matcher.type == "mnn_ratio" || features.type == "xfeat") return;
  throw std::invalid_argument("MatcherOptions.type: \"" + matcher.type +
                              "\" matches XFeat descriptors only, but FeatureOptions.type is \"" +
                              features.type + "\" (use \"mnn_ratio\" with it, or type \"xfeat\")");
}

std::unique_ptr<Matcher> MakeMatcher(const MatcherOptions& options) {
  options.Validate();
  if (options.type == "lighterglue" || options.type == "xfeat_mnn") {
    return MakeLearnedMatcher(options.type, options.weights_dir, LighterGlueOptionsFrom(options),
                              XFeatMnnOptionsFrom(options));
  }
  return std::make_unique<MutualRatioMatcher>(options);
}

}  // namespace odil::perception
