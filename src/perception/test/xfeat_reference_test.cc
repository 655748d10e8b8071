// Our XFeat (OpenCV DNN backbone + our post-processing) and our native LighterGlue against the
// ONNX files run by onnxruntime (tests/reference/run_onnx.js), on deterministic synthetic
// textured images made here. Needs ../shared/models (the user's weights, never in the repo) and
// Node with tests/reference's onnxruntime-node (scripts/install-deps.sh); skips with a message
// otherwise. docs/learned-matcher.md lists the measured agreement behind each tolerance.
#include <gtest/gtest.h>

#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <string>

#include "odil/perception/features.h"
#include "odil/perception/lighterglue.h"
#include "odil/perception/matcher.h"
#include "odil/perception/xfeat.h"

#ifndef ODIL_SOURCE_DIR
#error "ODIL_SOURCE_DIR must name the repository root (src/perception/CMakeLists.txt)"
#endif

namespace odil::perception {
namespace {

namespace fs = std::filesystem;

// --- Tolerances (each ~10x the largest difference measured here, docs/learned-matcher.md). ---
// Backbone, OpenCV DNN vs onnxruntime on the same 640x640 input (max |difference|; the maps are
// O(1): logits up to ~20, descriptors ~1-5, reliability in (0, 1)).
constexpr double kBackboneLogitTol = 1e-2;        // Measured 7.1e-4.
constexpr double kBackboneDescriptorTol = 2e-2;   // Measured 1.8e-3.
constexpr double kBackboneReliabilityTol = 2e-3;  // Measured 1.9e-4.
// Our post-processing vs the authors' end-to-end model on its own intermediate maps (float32
// arithmetic in a different order): scores (values ~1e-2 to 0.5) and unit descriptors.
constexpr double kScoreTol = 1e-6;       // Measured 1.0e-7.
constexpr double kDescriptorTol = 2e-6;  // Measured 2.1e-7.
// LighterGlue, ours vs onnxruntime on the same inputs: match probabilities in (0, 1].
constexpr double kMatchScoreTol = 2.5e-4;  // Measured 2.5e-5.

// Deterministic random numbers (SplitMix64) so the images do not depend on the standard
// library's distributions.
struct Rng {
  std::uint64_t state;
  std::uint64_t Next() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double Uniform(double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(Next() >> 11) / 9007199254740992.0;
  }
  int Int(int lo, int hi) {
    return lo + static_cast<int>(Next() % static_cast<std::uint64_t>(hi - lo + 1));
  }
};

// A cluttered texture: blobs, polygons and lines of random colour, lightly blurred.
cv::Mat MakeTexture(int rows, int cols, std::uint64_t seed) {
  Rng rng{seed};
  cv::Mat img(rows, cols, CV_8UC3, cv::Scalar(120, 120, 120));
  auto colour = [&] { return cv::Scalar(rng.Int(0, 255), rng.Int(0, 255), rng.Int(0, 255)); };
  const int area_units = rows * cols / 1000;
  for (int k = 0; k < area_units; ++k) {
    cv::circle(img, {rng.Int(0, cols - 1), rng.Int(0, rows - 1)}, rng.Int(2, 18), colour(),
               cv::FILLED, cv::LINE_AA);
  }
  for (int k = 0; k < area_units / 2; ++k) {
    std::vector<cv::Point> poly;
    const cv::Point c(rng.Int(0, cols - 1), rng.Int(0, rows - 1));
    for (int v = 0; v < 4; ++v) poly.emplace_back(c.x + rng.Int(-20, 20), c.y + rng.Int(-20, 20));
    cv::fillConvexPoly(img, poly, colour(), cv::LINE_AA);
  }
  for (int k = 0; k < area_units / 3; ++k) {
    cv::line(img, {rng.Int(0, cols - 1), rng.Int(0, rows - 1)},
             {rng.Int(0, cols - 1), rng.Int(0, rows - 1)}, colour(), rng.Int(1, 3), cv::LINE_AA);
  }
  cv::GaussianBlur(img, img, {3, 3}, 0.8);
  return img;
}

// Image b = image a under H_ba (a 7° rotation, 0.92 scale, a shift and a little perspective).
cv::Matx33d PairHomography(const cv::Size& size) {
  const double c = std::cos(7.0 * CV_PI / 180.0) * 0.92, s = std::sin(7.0 * CV_PI / 180.0) * 0.92;
  const cv::Matx33d to_centre(1, 0, -size.width / 2.0, 0, 1, -size.height / 2.0, 0, 0, 1);
  const cv::Matx33d rotate(c, -s, 18.0, s, c, -9.0, 2e-5, -1e-5, 1);
  const cv::Matx33d back(1, 0, size.width / 2.0, 0, 1, size.height / 2.0, 0, 0, 1);
  return back * rotate * to_centre;
}

void WriteFloats(const fs::path& path, const float* data, std::size_t n) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(n * sizeof(float)));
}

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream contents;
  contents << in.rdbuf();
  return contents.str();
}

template <typename T>
std::vector<T> ReadArray(const fs::path& path) {
  const std::string bytes = ReadFile(path);
  std::vector<T> v(bytes.size() / sizeof(T));
  std::memcpy(v.data(), bytes.data(), v.size() * sizeof(T));
  return v;
}

nlohmann::json Input(const std::string& file, std::vector<int> dims) {
  return {{"file", file}, {"dims", dims}, {"type", "float32"}};
}

RowMatrixXf FromMat(const cv::Mat& m) {
  return Eigen::Map<const RowMatrixXf>(m.ptr<float>(), m.rows, m.cols);
}

// Everything computed once for the suite: our outputs and onnxruntime's.
struct Shared {
  std::string skip_reason;
  fs::path dir;
  std::map<std::string, nlohmann::json> manifests;  // prefix -> outputs.json

  // Backbone on one 640x640 input.
  XFeatMaps dnn_maps;
  // End-to-end model input (640 rows x 360 cols) and its size after its own resize to 352.
  cv::Mat e2e_image;
  // The textured pair, our features, LighterGlue's input as normalized arrays.
  cv::Mat image_a, image_b;
  cv::Matx33d H_ba;
  FeatureSet features_a, features_b;
  RowMatrixXf kpts_a, kpts_b, desc_a, desc_b;
  std::vector<Match> glue_matches;  // Ours, before the threshold.
  std::unique_ptr<LighterGlueMatcher> glue;

  const nlohmann::json& Output(const std::string& prefix, const std::string& name) const {
    return manifests.at(prefix).at("outputs").at(name);
  }
  std::vector<float> Floats(const std::string& prefix, const std::string& name) const {
    return ReadArray<float>(dir / Output(prefix, name).at("file").get<std::string>());
  }
};

Shared* shared = nullptr;

class XFeatReference : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    shared = new Shared;
    const fs::path models = fs::path(ODIL_SOURCE_DIR) / ".." / "shared" / "models";
    const fs::path reference = fs::path(ODIL_SOURCE_DIR) / "tests" / "reference";
    for (const char* f : {kXFeatBackboneFile, "xfeat_1024_640x360.onnx", kLighterGlueFile}) {
      if (!fs::is_regular_file(models / f)) {
        shared->skip_reason = (models / f).string() +
                              " not found (the weights are not part of "
                              "the repository; see docs/learned-matcher.md)";
        return;
      }
    }
    const std::string probe = "cd '" + reference.string() +
                              "' && node -e \"require('onnxruntime-node')\" >/dev/null 2>&1";
    if (std::system(probe.c_str()) != 0) {
      shared->skip_reason = "node with onnxruntime-node not available (run npm ci in " +
                            reference.string() + ", as scripts/install-deps.sh does)";
      return;
    }
    shared->dir = fs::temp_directory_path() /
                  ("odil_xfeat_reference_" + std::to_string(static_cast<long>(::getpid())));
    fs::create_directories(shared->dir);
    Shared& s = *shared;
    nlohmann::json runs = nlohmann::json::array();

    // 1. Backbone: the network input our extractor builds for a textured 848x480 image.
    XFeatExtractor xfeat(models.string());
    const cv::Mat frame = MakeTexture(480, 848, 11);
    const cv::Mat blob = xfeat.MakeInputBlob(frame, xfeat.options().input_scale);
    WriteFloats(s.dir / "backbone_in.bin", blob.ptr<float>(), blob.total());
    s.dnn_maps = xfeat.RunBackbone(blob);
    runs.push_back({{"model", (models / kXFeatBackboneFile).string()},
                    {"prefix", "backbone_"},
                    {"inputs", {{"input", Input("backbone_in.bin", {1, 3, 640, 640})}}}});

    // 2. The authors' end-to-end export on a 640 x 360 (rows x cols) image, with its backbone
    // outputs exposed so that our post-processing can run on exactly the same maps.
    s.e2e_image = MakeTexture(640, 360, 23);
    cv::Mat e2e_f;
    s.e2e_image.convertTo(e2e_f, CV_32FC3, 1.0 / 255.0);
    const cv::Mat e2e_blob = cv::dnn::blobFromImage(e2e_f);
    WriteFloats(s.dir / "e2e_in.bin", e2e_blob.ptr<float>(), e2e_blob.total());
    runs.push_back({{"model", (models / "xfeat_1024_640x360.onnx").string()},
                    {"prefix", "e2e_"},
                    {"inputs", {{"images", Input("e2e_in.bin", {1, 3, 640, 360})}}},
                    {"extra_outputs",
                     {"/net/keypoint_head/keypoint_head.3/Conv_output_0",
                      "/net/block_fusion/block_fusion.2/Conv_output_0",
                      "/net/heatmap_head/heatmap_head.3/Sigmoid_output_0"}}});

    // 3. LighterGlue on our XFeat features of a textured pair related by a known homography.
    s.image_a = MakeTexture(480, 848, 5);
    s.H_ba = PairHomography(s.image_a.size());
    cv::warpPerspective(s.image_a, s.image_b, s.H_ba, s.image_a.size(), cv::INTER_LINEAR,
                        cv::BORDER_REFLECT_101);
    s.features_a = xfeat.Extract(s.image_a, cv::Mat());
    s.features_b = xfeat.Extract(s.image_b, cv::Mat());
    s.kpts_a = LighterGlueMatcher::NormalizeKeypoints(s.features_a.keypoints, s.image_a.size());
    s.kpts_b = LighterGlueMatcher::NormalizeKeypoints(s.features_b.keypoints, s.image_b.size());
    s.desc_a = FromMat(s.features_a.descriptors);
    s.desc_b = FromMat(s.features_b.descriptors);
    WriteFloats(s.dir / "kpts0.bin", s.kpts_a.data(), static_cast<std::size_t>(s.kpts_a.size()));
    WriteFloats(s.dir / "kpts1.bin", s.kpts_b.data(), static_cast<std::size_t>(s.kpts_b.size()));
    WriteFloats(s.dir / "desc0.bin", s.desc_a.data(), static_cast<std::size_t>(s.desc_a.size()));
    WriteFloats(s.dir / "desc1.bin", s.desc_b.data(), static_cast<std::size_t>(s.desc_b.size()));
    const int na = static_cast<int>(s.kpts_a.rows()), nb = static_cast<int>(s.kpts_b.rows());
    runs.push_back({{"model", (models / kLighterGlueFile).string()},
                    {"prefix", "glue_"},
                    {"inputs",
                     {{"kpts0", Input("kpts0.bin", {1, na, 2})},
                      {"kpts1", Input("kpts1.bin", {1, nb, 2})},
                      {"desc0", Input("desc0.bin", {1, na, 64})},
                      {"desc1", Input("desc1.bin", {1, nb, 64})}}}});
    s.glue = LoadLighterGlue(models.string());
    s.glue_matches = s.glue->MatchNormalized(s.kpts_a, s.desc_a, s.kpts_b, s.desc_b);
    // Timing diagnostics for docs/learned-matcher.md (printed, never asserted): wall and
    // thread-CPU time of the second of two calls (warm caches), OpenCV limited to this thread
    // so that CPU time is the whole cost on one core.
    {
      const int threads = cv::getNumThreads();
      cv::setNumThreads(1);
      auto cpu_ms = [] {
        timespec ts;
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
        return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
      };
      auto time = [&](const char* label, const auto& f) {
        f();
        const double c0 = cpu_ms();
        const auto w0 = std::chrono::steady_clock::now();
        f();
        std::printf("timing: %s: %.1f ms wall, %.1f ms CPU\n", label,
                    std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - w0)
                        .count(),
                    cpu_ms() - c0);
      };
      time("XFeat extract 848x480 full frame", [&] { (void)xfeat.Extract(s.image_a, cv::Mat()); });
      const XFeatTiming t = xfeat.last_timing();
      std::printf("timing:   parts (wall): preprocess %.1f, network %.1f, detection %.1f ms\n",
                  t.preprocess_ms, t.network_ms, t.detection_ms);
      time("LighterGlue 1024 x 1024",
           [&] { (void)s.glue->MatchNormalized(s.kpts_a, s.desc_a, s.kpts_b, s.desc_b); });
      const LighterGlueTiming g = s.glue->last_timing();
      std::printf("timing:   parts (wall): encoding %.1f, layers %.1f, assignment %.1f ms\n",
                  g.encoding_ms, g.layers_ms, g.assignment_ms);
      const int half = na / 2;
      time("LighterGlue 512 x 512", [&] {
        (void)s.glue->MatchNormalized(s.kpts_a.topRows(half), s.desc_a.topRows(half),
                                      s.kpts_b.topRows(half), s.desc_b.topRows(half));
      });
      time("XFeat MNN 1024 x 1024",
           [&] { (void)XFeatMnnMatcher().Match(s.features_a, s.features_b); });
      SiftExtractor sift;
      FeatureSet sa, sb;
      time("SIFT extract 848x480 full frame (downscale 0.5)",
           [&] { sa = sift.Extract(s.image_a, cv::Mat()); });
      sb = sift.Extract(s.image_b, cv::Mat());
      time("SIFT MNN-ratio", [&] { (void)MutualRatioMatcher().Match(sa, sb); });
      std::printf("timing:   SIFT %zu x %zu keypoints\n", sa.size(), sb.size());
      cv::setNumThreads(threads);
    }
    std::ofstream(s.dir / "job.json") << nlohmann::json{{"runs", runs}}.dump(1);
    const std::string command = "cd '" + reference.string() + "' && node run_onnx.js '" +
                                (s.dir / "job.json").string() + "' > '" +
                                (s.dir / "node.log").string() + "' 2>&1";
    if (std::system(command.c_str()) != 0) {
      ADD_FAILURE() << "run_onnx.js failed: " << ReadFile(s.dir / "node.log");
      return;
    }
    for (const char* prefix : {"backbone_", "e2e_", "glue_"}) {
      std::ifstream in(s.dir / (std::string(prefix) + "outputs.json"));
      s.manifests[prefix] = nlohmann::json::parse(in);
      std::printf("timing: onnxruntime (1 thread) %srun %.1f ms\n", prefix,
                  s.manifests[prefix].at("run_ms").get<double>());
    }
  }

  static void TearDownTestSuite() {
    if (!shared->dir.empty() && std::getenv("ODIL_KEEP_REFERENCE") == nullptr) {
      fs::remove_all(shared->dir);
    }
    delete shared;
    shared = nullptr;
  }

  void SetUp() override {
    if (!shared->skip_reason.empty()) GTEST_SKIP() << shared->skip_reason;
    if (shared->manifests.size() != 3) GTEST_SKIP() << "reference run failed (reported above)";
  }
};

double MaxAbsDiff(const std::vector<float>& a, const std::vector<float>& b) {
  EXPECT_EQ(a.size(), b.size());
  double m = 0.0;
  for (std::size_t k = 0; k < std::min(a.size(), b.size()); ++k) {
    m = std::max(m, static_cast<double>(std::abs(a[k] - b[k])));
  }
  return m;
}

TEST_F(XFeatReference, BackboneThroughOpenCvDnnMatchesOnnxRuntime) {
  const Shared& s = *shared;
  // Outputs by channel count, as RunBackbone identifies them.
  std::vector<float> ort_desc, ort_logits, ort_rel;
  for (const auto& [name, spec] : s.manifests.at("backbone_").at("outputs").items()) {
    const int channels = spec.at("dims")[1].get<int>();
    (channels == 64   ? ort_desc
     : channels == 65 ? ort_logits
                      : ort_rel) = s.Floats("backbone_", name);
  }
  const double d_desc = MaxAbsDiff(s.dnn_maps.descriptors, ort_desc);
  const double d_logits = MaxAbsDiff(s.dnn_maps.logits, ort_logits);
  const double d_rel = MaxAbsDiff(s.dnn_maps.reliability, ort_rel);
  std::printf("backbone max |DNN - ORT|: descriptors %.3g, logits %.3g, reliability %.3g\n", d_desc,
              d_logits, d_rel);
  EXPECT_LT(d_desc, kBackboneDescriptorTol);
  EXPECT_LT(d_logits, kBackboneLogitTol);
  EXPECT_LT(d_rel, kBackboneReliabilityTol);

  // Keypoints from the two backbones' maps: how many agree exactly (pixel and rank-insensitive).
  XFeatMaps ort_maps = s.dnn_maps;
  ort_maps.descriptors = ort_desc;
  ort_maps.logits = ort_logits;
  ort_maps.reliability = ort_rel;
  const XFeatKeypoints from_dnn = ExtractXFeatKeypoints(s.dnn_maps, {});
  const XFeatKeypoints from_ort = ExtractXFeatKeypoints(ort_maps, {});
  std::set<std::pair<int, int>> ort_set;
  for (const cv::Point& p : from_ort.pixels) ort_set.insert({p.x, p.y});
  std::size_t common = 0;
  for (const cv::Point& p : from_dnn.pixels) common += ort_set.count({p.x, p.y});
  std::printf("keypoints from DNN vs ORT maps: %zu of %zu identical\n", common, from_ort.size());
  ASSERT_EQ(from_ort.size(), 1024u);
  // Only candidates tied to within the backbone's float noise at the top-k cut can differ.
  EXPECT_GE(common, from_ort.size() - 5);
}

TEST_F(XFeatReference, PostProcessingMatchesEndToEndModel) {
  const Shared& s = *shared;
  XFeatMaps maps;
  const auto logits_spec = s.Output("e2e_", "/net/keypoint_head/keypoint_head.3/Conv_output_0");
  maps.rows = logits_spec.at("dims")[2].get<int>();
  maps.cols = logits_spec.at("dims")[3].get<int>();
  ASSERT_EQ(maps.rows, 80);
  ASSERT_EQ(maps.cols, 44);  // The model resizes 360 columns to 352 (a multiple of 32).
  maps.logits = s.Floats("e2e_", "/net/keypoint_head/keypoint_head.3/Conv_output_0");
  maps.descriptors = s.Floats("e2e_", "/net/block_fusion/block_fusion.2/Conv_output_0");
  maps.reliability = s.Floats("e2e_", "/net/heatmap_head/heatmap_head.3/Sigmoid_output_0");
  const XFeatKeypoints ours = ExtractXFeatKeypoints(maps, {});

  const std::vector<float> ref_kpts = s.Floats("e2e_", "keypoints");
  const std::vector<float> ref_scores = s.Floats("e2e_", "scores");
  const std::vector<float> ref_desc = s.Floats("e2e_", "descriptors");
  const std::size_t n = ref_scores.size();
  ASSERT_EQ(n, 1024u) << "the textured image should fill the model's top-1024";
  ASSERT_EQ(ours.size(), n);
  // The model scales x by 360 / 352 back to its input; undo that to compare network pixels.
  const double rw = 360.0 / 352.0;
  double max_score = 0.0, max_desc = 0.0;
  int identical = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double x = ref_kpts[2 * k] / rw, y = ref_kpts[2 * k + 1];
    if (std::abs(x - ours.pixels[k].x) < 1e-3 && std::abs(y - ours.pixels[k].y) < 1e-3) ++identical;
    max_score = std::max(max_score, std::abs(static_cast<double>(ref_scores[k] - ours.scores[k])));
    for (int c = 0; c < 64; ++c) {
      max_desc =
          std::max(max_desc,
                   std::abs(static_cast<double>(
                       ref_desc[64 * k + c] - ours.descriptors.at<float>(static_cast<int>(k), c))));
    }
  }
  std::printf(
      "post-processing vs end-to-end model: %d/%zu keypoints identical (same order), "
      "max |score diff| %.3g, max |descriptor diff| %.3g\n",
      identical, n, max_score, max_desc);
  EXPECT_EQ(identical, static_cast<int>(n));
  EXPECT_LT(max_score, kScoreTol);
  EXPECT_LT(max_desc, kDescriptorTol);
}

TEST_F(XFeatReference, LighterGlueMatchesOnnxRuntime) {
  const Shared& s = *shared;
  const auto matches_spec = s.Output("glue_", "matches");
  const std::vector<std::int64_t> ref =
      ReadArray<std::int64_t>(s.dir / matches_spec.at("file").get<std::string>());
  const std::vector<float> ref_scores = s.Floats("glue_", "scores");
  ASSERT_EQ(ref.size(), 2 * ref_scores.size());
  std::map<std::pair<int, int>, float> ref_map;
  for (std::size_t k = 0; k < ref_scores.size(); ++k) {
    ref_map[{static_cast<int>(ref[2 * k]), static_cast<int>(ref[2 * k + 1])}] = ref_scores[k];
  }
  std::size_t identical = 0, confident = 0;
  double max_diff = 0.0;
  for (const Match& m : s.glue_matches) {
    const auto it = ref_map.find({m.index_a, m.index_b});
    if (it == ref_map.end()) continue;
    ++identical;
    max_diff = std::max(max_diff, std::abs(static_cast<double>(it->second - m.score)));
    if (m.score > 0.1f) ++confident;
  }
  std::printf(
      "LighterGlue: %zu ours, %zu reference, %zu identical (%zu with p > 0.1), "
      "max |score diff| %.3g; %zu x %zu keypoints\n",
      s.glue_matches.size(), ref_scores.size(), identical, confident, max_diff, s.features_a.size(),
      s.features_b.size());
  EXPECT_GT(confident, 200u) << "the textured pair should give hundreds of confident matches";
  EXPECT_EQ(s.glue_matches.size(), ref_scores.size());
  EXPECT_EQ(identical, ref_scores.size());
  EXPECT_LT(max_diff, kMatchScoreTol);
}

// Fraction of `matches` (a -> b) within kCorrectPx of the homography that made image b, among
// those whose expected position lies where b shows a's pixels (the warp reflected the border).
struct HomographyAgreement {
  int inside = 0, correct = 0;
  double median_px = 0.0;
  double fraction() const { return inside > 0 ? static_cast<double>(correct) / inside : 0.0; }
};
HomographyAgreement CheckHomography(const FeatureSet& a, const FeatureSet& b,
                                    const std::vector<Match>& matches, const cv::Matx33d& H_ba) {
  // XFeat keypoints lie on the network's pixel grid (1.33 px at input_scale 0.75) and each
  // image's detection may move by a grid pixel under the 0.92 scale and 7° rotation:
  // |error| up to ~2 * 1.33 * sqrt(2) = 3.8 px for a right match.
  constexpr double kCorrectPx = 4.0;
  HomographyAgreement r;
  std::vector<double> errors;
  for (const Match& m : matches) {
    const cv::Point2f pa = a.keypoints[static_cast<std::size_t>(m.index_a)].pt;
    const cv::Point2f pb = b.keypoints[static_cast<std::size_t>(m.index_b)].pt;
    const cv::Vec3d q = H_ba * cv::Vec3d(pa.x, pa.y, 1.0);
    const cv::Point2d expected(q[0] / q[2], q[1] / q[2]);
    if (expected.x < 8 || expected.y < 8 || expected.x > b.image_size.width - 9 ||
        expected.y > b.image_size.height - 9) {
      continue;
    }
    ++r.inside;
    const double e = cv::norm(cv::Point2d(pb) - expected);
    errors.push_back(e);
    if (e < kCorrectPx) ++r.correct;
  }
  if (!errors.empty()) {
    std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
    r.median_px = errors[errors.size() / 2];
  }
  return r;
}

// Independent of the reference: the confident matches obey the homography that made image b.
TEST_F(XFeatReference, MatchesFollowTheKnownHomography) {
  const Shared& s = *shared;
  const HomographyAgreement glue = CheckHomography(
      s.features_a, s.features_b, s.glue->Match(s.features_a, s.features_b), s.H_ba);
  const HomographyAgreement mnn = CheckHomography(
      s.features_a, s.features_b, XFeatMnnMatcher().Match(s.features_a, s.features_b), s.H_ba);
  // SIFT with its default matcher on the same pair, for comparison (not asserted).
  SiftExtractor sift;
  const FeatureSet sa = sift.Extract(s.image_a, cv::Mat()), sb = sift.Extract(s.image_b, cv::Mat());
  const HomographyAgreement sift_r =
      CheckHomography(sa, sb, MutualRatioMatcher().Match(sa, sb), s.H_ba);
  for (const auto& [label, r] :
       {std::pair<const char*, HomographyAgreement>{"XFeat+LighterGlue", glue},
        {"XFeat+MNN", mnn},
        {"SIFT+MNN-ratio", sift_r}}) {
    std::printf("%s: %d of %d matches within 4 px of the homography (%.1f%%), median %.2f px\n",
                label, r.correct, r.inside, 100.0 * r.fraction(), r.median_px);
  }
  // Measured 87% (LighterGlue, 507 matches) and 76% (MNN, 576): bounds ~7 points below.
  EXPECT_GT(glue.inside, 300);
  EXPECT_GT(glue.fraction(), 0.8);
  EXPECT_GT(mnn.inside, 300);
  EXPECT_GT(mnn.fraction(), 0.7);
  // LighterGlue's point: fewer wrong matches than plain mutual nearest neighbours.
  EXPECT_GT(glue.fraction(), mnn.fraction());
}

// Self-matching: every keypoint matched to itself with high probability (a property of the
// trained network, not of the implementation's plumbing alone).
TEST_F(XFeatReference, LighterGlueMatchesAnImageToItself) {
  const Shared& s = *shared;
  const std::vector<Match> m = s.glue->Match(s.features_a, s.features_a);
  int identity = 0;
  for (const Match& x : m) identity += x.index_a == x.index_b;
  std::printf("self-match: %zu matches, %d identity, of %zu keypoints\n", m.size(), identity,
              s.features_a.size());
  EXPECT_EQ(identity, static_cast<int>(m.size()));
  EXPECT_GT(m.size(), 0.8 * s.features_a.size());
}

}  // namespace
}  // namespace odil::perception
