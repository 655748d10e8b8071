#include "odil/perception/xfeat.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "odil/config/user_path.h"
#include "odil/geometry/check.h"
#include "odil/perception/onnx_weights.h"

namespace odil::perception {
namespace {

constexpr int kDescriptorDim = 64;
constexpr int kCellPositions = 64;  // 8 x 8 pixels per cell; channel 64 is the dustbin.

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// The reference samples with grid_sample(align_corners = false) at grid coordinates normalized
// by (size - 1): g = 2 x / (size - 1) - 1, and grid_sample maps g back to the sampled map's pixel
// coordinate ((g + 1) * map_size - 1) / 2. The float operations are kept in the reference's
// order so that the nearest-pixel rounding below decides ties the same way.
float SamplePosition(int x, int size, int map_size) {
  const float g = static_cast<float>(x) / static_cast<float>(size - 1) * 2.0f - 1.0f;
  return ((g + 1.0f) * static_cast<float>(map_size) - 1.0f) / 2.0f;
}

// Bicubic weights (Keys, a = -0.75: PyTorch's and ONNX's cubic) for fractional offset t.
void CubicWeights(float t, float w[4]) {
  constexpr float a = -0.75f;
  const float x0 = t + 1.0f, x1 = t, x2 = 1.0f - t;
  w[0] = ((a * x0 - 5.0f * a) * x0 + 8.0f * a) * x0 - 4.0f * a;
  w[1] = ((a + 2.0f) * x1 - (a + 3.0f)) * x1 * x1 + 1.0f;
  w[2] = ((a + 2.0f) * x2 - (a + 3.0f)) * x2 * x2 + 1.0f;
  w[3] = 1.0f - w[0] - w[1] - w[2];
}

}  // namespace

void XFeatMaps::CheckSizes() const {
  ODIL_CHECK(rows > 0 && cols > 0, "XFeatMaps: empty grid");
  const std::size_t n = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  ODIL_CHECK(descriptors.size() == kDescriptorDim * n, "XFeatMaps: descriptors size");
  ODIL_CHECK(logits.size() == (kCellPositions + 1) * n, "XFeatMaps: logits size");
  ODIL_CHECK(reliability.size() == n, "XFeatMaps: reliability size");
}

void XFeatDetectionOptions::Validate() const {
  if (top_k < 1) throw std::invalid_argument("XFeatDetectionOptions.top_k: must be >= 1");
  if (!(detection_threshold >= 0.0 && detection_threshold < 1.0)) {
    throw std::invalid_argument("XFeatDetectionOptions.detection_threshold: must be in [0, 1)");
  }
  if (nms_kernel < 1 || nms_kernel % 2 == 0) {
    throw std::invalid_argument("XFeatDetectionOptions.nms_kernel: must be odd and >= 1");
  }
}

void XFeatOptions::Validate() const {
  detection.Validate();
  if (!(input_scale > 0.0 && input_scale <= 4.0)) {
    throw std::invalid_argument("XFeatOptions.input_scale: must be in (0, 4]");
  }
  if (context_margin_px < 0) {
    throw std::invalid_argument("XFeatOptions.context_margin_px: must be >= 0");
  }
}

XFeatKeypoints ExtractXFeatKeypoints(const XFeatMaps& maps, const XFeatDetectionOptions& options,
                                     const cv::Mat& valid) {
  maps.CheckSizes();
  const int rows = maps.rows, cols = maps.cols;
  const int height = maps.input_rows(), width = maps.input_cols();
  ODIL_CHECK(
      valid.empty() || (valid.type() == CV_8UC1 && valid.rows == height && valid.cols == width),
      "ExtractXFeatKeypoints: valid must be empty or CV_8UC1 of the input's size");
  const std::size_t plane = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);

  // Softmax over each cell's 65 logits; the 64 position probabilities become the cell's 8x8
  // block of the full-resolution heatmap (channel 8a + b -> pixel row 8i + a, column 8j + b).
  cv::Mat heat(height, width, CV_32F);
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) {
      const std::size_t cell = static_cast<std::size_t>(i) * cols + j;
      float max_logit = -INFINITY;
      for (int c = 0; c <= kCellPositions; ++c) {
        max_logit = std::max(max_logit, maps.logits[c * plane + cell]);
      }
      float e[kCellPositions + 1];
      float sum = 0.0f;
      for (int c = 0; c <= kCellPositions; ++c) {
        e[c] = std::exp(maps.logits[c * plane + cell] - max_logit);
        sum += e[c];
      }
      for (int c = 0; c < kCellPositions; ++c) {
        heat.at<float>(8 * i + c / 8, 8 * j + c % 8) = e[c] / sum;
      }
    }
  }

  // NMS: a keypoint is a pixel equal to the maximum of its nms_kernel^2 window (the image border
  // does not count as larger) and above the threshold. cv::dilate with a rectangular kernel is
  // that windowed maximum; BORDER_CONSTANT -inf keeps the border out of it as max-pooling's
  // padding does.
  cv::Mat local_max;
  cv::dilate(heat, local_max,
             cv::getStructuringElement(cv::MORPH_RECT, {options.nms_kernel, options.nms_kernel}),
             {-1, -1}, 1, cv::BORDER_CONSTANT, cv::Scalar(-INFINITY));
  const float threshold = static_cast<float>(options.detection_threshold);

  struct Candidate {
    cv::Point pixel;
    float score;
  };
  std::vector<Candidate> candidates;
  for (int y = 0; y < height; ++y) {  // Raster order, as the reference's nonzero().
    const float* h = heat.ptr<float>(y);
    const float* m = local_max.ptr<float>(y);
    const unsigned char* ok = valid.empty() ? nullptr : valid.ptr<unsigned char>(y);
    for (int x = 0; x < width; ++x) {
      if (!(h[x] == m[x] && h[x] > threshold)) continue;
      if (ok != nullptr && ok[x] == 0) continue;
      // Score = heatmap (nearest) x reliability (bilinear on the cell grid), both sampled the
      // reference's way. Nearest rounds half to even (std::nearbyint, as grid_sample does); at
      // the last row / column that lands outside the map, whose zero padding gives score 0.
      const float hx = SamplePosition(x, width, width), hy = SamplePosition(y, height, height);
      const int nx = static_cast<int>(std::nearbyint(hx)),
                ny = static_cast<int>(std::nearbyint(hy));
      const float h_nearest =
          (nx >= 0 && nx < width && ny >= 0 && ny < height) ? heat.at<float>(ny, nx) : 0.0f;
      const float rx = SamplePosition(x, width, cols), ry = SamplePosition(y, height, rows);
      const int x0 = static_cast<int>(std::floor(rx)), y0 = static_cast<int>(std::floor(ry));
      const float fx = rx - static_cast<float>(x0), fy = ry - static_cast<float>(y0);
      float r = 0.0f;
      for (int dy = 0; dy < 2; ++dy) {
        for (int dx = 0; dx < 2; ++dx) {
          const int cx = x0 + dx, cy = y0 + dy;
          if (cx < 0 || cx >= cols || cy < 0 || cy >= rows) continue;
          const float w = (dx ? fx : 1.0f - fx) * (dy ? fy : 1.0f - fy);
          r += w * maps.reliability[static_cast<std::size_t>(cy) * cols + cx];
        }
      }
      float score = h_nearest * r;
      // The reference pads its keypoint list with (0, 0) and marks those -1; a real keypoint at
      // the corner pixel is dropped with them. Kept for exact agreement (one pixel).
      if (x == 0 && y == 0) score = -1.0f;
      if (score > 0.0f) candidates.push_back({{x, y}, score});
    }
  }
  // Highest scores first; ties keep raster order.
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
  if (static_cast<int>(candidates.size()) > options.top_k) candidates.resize(options.top_k);

  // Dense descriptors L2-normalized per cell (as the reference does before sampling), sampled
  // bicubically with zero padding, normalized again.
  std::vector<float> unit(maps.descriptors.size());
  for (std::size_t cell = 0; cell < plane; ++cell) {
    float norm2 = 0.0f;
    for (int c = 0; c < kDescriptorDim; ++c) {
      const float v = maps.descriptors[c * plane + cell];
      norm2 += v * v;
    }
    const float inv = 1.0f / std::max(std::sqrt(norm2), 1e-12f);
    for (int c = 0; c < kDescriptorDim; ++c) {
      unit[c * plane + cell] = maps.descriptors[c * plane + cell] * inv;
    }
  }

  XFeatKeypoints out;
  out.descriptors.create(static_cast<int>(candidates.size()), kDescriptorDim, CV_32F);
  for (std::size_t k = 0; k < candidates.size(); ++k) {
    const cv::Point p = candidates[k].pixel;
    out.pixels.push_back(p);
    out.scores.push_back(candidates[k].score);
    const float sx = SamplePosition(p.x, width, cols), sy = SamplePosition(p.y, height, rows);
    const float fx0 = std::floor(sx), fy0 = std::floor(sy);
    float wx[4], wy[4];
    CubicWeights(sx - fx0, wx);
    CubicWeights(sy - fy0, wy);
    const int x0 = static_cast<int>(fx0) - 1, y0 = static_cast<int>(fy0) - 1;
    float* d = out.descriptors.ptr<float>(static_cast<int>(k));
    std::fill(d, d + kDescriptorDim, 0.0f);
    for (int a = 0; a < 4; ++a) {
      const int cy = y0 + a;
      if (cy < 0 || cy >= rows) continue;
      for (int b = 0; b < 4; ++b) {
        const int cx = x0 + b;
        if (cx < 0 || cx >= cols) continue;
        const float w = wy[a] * wx[b];
        const std::size_t cell = static_cast<std::size_t>(cy) * cols + cx;
        for (int c = 0; c < kDescriptorDim; ++c) d[c] += w * unit[c * plane + cell];
      }
    }
    float norm2 = 0.0f;
    for (int c = 0; c < kDescriptorDim; ++c) norm2 += d[c] * d[c];
    const float inv = 1.0f / std::max(std::sqrt(norm2), 1e-12f);
    for (int c = 0; c < kDescriptorDim; ++c) d[c] *= inv;
  }
  return out;
}

struct XFeatExtractor::Net {
  cv::dnn::Net net;
  std::vector<std::string> output_names;
};

XFeatExtractor::XFeatExtractor(const std::string& weights_dir, const XFeatOptions& options)
    : options_(options), net_(std::make_unique<Net>()) {
  options_.Validate();
  const std::string path = (std::filesystem::path(weights_dir) / kXFeatBackboneFile).string();
  const std::string problem = config::RegularFileProblem(path);
  if (!problem.empty()) {
    throw std::invalid_argument(config::ShownText(path) + ": XFeat backbone weights: " + problem +
                                " (download " + std::string(kXFeatBackboneFile) +
                                " separately and pass its directory as the weights directory)");
  }
  // Our own parser first: a clear message for a wrong or corrupt file, and a check that this is
  // the 640x640 XFeat backbone (input "input", three outputs) before OpenCV sees it.
  const onnx::Model model = onnx::LoadModel(path);
  if (model.outputs.size() != 3 || model.FindTensor("keypoint_head.3.weight") == nullptr ||
      model.FindTensor("block_fusion.2.weight") == nullptr) {
    throw std::invalid_argument(path +
                                ": not the XFeat backbone (expected three outputs and the "
                                "tensors keypoint_head.3.weight, block_fusion.2.weight)");
  }
  try {
    net_->net = cv::dnn::readNetFromONNX(path);
  } catch (const cv::Exception& e) {
    throw std::invalid_argument(path + ": OpenCV DNN cannot load it: " + e.what());
  }
  net_->net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net_->net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  net_->output_names = model.outputs;
}

XFeatExtractor::~XFeatExtractor() = default;

XFeatMaps XFeatExtractor::RunBackbone(const cv::Mat& input_blob) {
  ODIL_CHECK(input_blob.dims == 4 && input_blob.size[0] == 1 && input_blob.size[1] == 3 &&
                 input_blob.size[2] == kInputSize && input_blob.size[3] == kInputSize &&
                 input_blob.type() == CV_32F,
             "XFeatExtractor::RunBackbone: input must be 1x3x640x640 CV_32F");
  net_->net.setInput(input_blob);
  std::vector<cv::Mat> outputs;
  net_->net.forward(outputs, net_->output_names);
  XFeatMaps maps;
  maps.rows = maps.cols = kInputSize / 8;
  // Identify the outputs by channel count (64 descriptors, 65 logits, 1 reliability): the
  // exporter's output names are arbitrary numbers.
  for (const cv::Mat& out : outputs) {
    ODIL_CHECK(out.dims == 4 && out.size[2] == maps.rows && out.size[3] == maps.cols,
               "XFeat backbone: unexpected output shape");
    const float* p = out.ptr<float>();
    std::vector<float> values(p, p + out.total());
    if (out.size[1] == kDescriptorDim) {
      maps.descriptors = std::move(values);
    } else if (out.size[1] == kCellPositions + 1) {
      maps.logits = std::move(values);
    } else if (out.size[1] == 1) {
      maps.reliability = std::move(values);
    }
  }
  maps.CheckSizes();
  return maps;
}

cv::Mat XFeatExtractor::MakeInputBlob(const cv::Mat& image, double scale) const {
  ODIL_CHECK(image.type() == CV_8UC3 || image.type() == CV_8UC1,
             "MakeInputBlob: image must be CV_8UC3 or CV_8UC1");
  const cv::Size scaled(static_cast<int>(std::lround(image.cols * scale)),
                        static_cast<int>(std::lround(image.rows * scale)));
  ODIL_CHECK(scaled.width >= 2 && scaled.height >= 2 && scaled.width <= kInputSize &&
                 scaled.height <= kInputSize,
             "MakeInputBlob: scaled image must be 2..640 px on each side");
  cv::Mat resized;
  if (scaled == image.size()) {
    resized = image;
  } else {
    // Bilinear, as the authors' preprocessing resizes.
    cv::resize(image, resized, scaled, 0, 0, cv::INTER_LINEAR);
  }
  cv::Mat rgb;
  if (resized.channels() == 1) {
    cv::cvtColor(resized, rgb, cv::COLOR_GRAY2RGB);
  } else {
    rgb = resized;
  }
  cv::Mat canvas;
  cv::copyMakeBorder(rgb, canvas, 0, kInputSize - scaled.height, 0, kInputSize - scaled.width,
                     cv::BORDER_REFLECT_101);
  cv::Mat canvas_f;
  canvas.convertTo(canvas_f, CV_32FC3, 1.0 / 255.0);
  // The network averages the three channels itself, so their order does not matter.
  return cv::dnn::blobFromImage(canvas_f, 1.0, cv::Size(), cv::Scalar(), false, false, CV_32F);
}

FeatureSet XFeatExtractor::Extract(const cv::Mat& rgb, const cv::Mat& mask) {
  return ExtractInRoi(rgb, cv::Rect(), mask);
}

FeatureSet XFeatExtractor::ExtractInRoi(const cv::Mat& rgb, const cv::Rect& roi,
                                        const cv::Mat& mask) {
  if (rgb.empty() || (rgb.type() != CV_8UC3 && rgb.type() != CV_8UC1)) {
    throw std::invalid_argument("XFeatExtractor: image must be non-empty CV_8UC3 or CV_8UC1");
  }
  if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != rgb.size())) {
    throw std::invalid_argument("XFeatExtractor: mask must be empty or CV_8UC1 of the image size");
  }
  const auto t0 = std::chrono::steady_clock::now();
  timing_ = {};
  FeatureSet set;
  set.image_size = rgb.size();
  set.descriptors.create(0, kDescriptorDim, CV_32F);
  const cv::Rect image_rect(0, 0, rgb.cols, rgb.rows);
  cv::Rect region = roi.empty() ? image_rect : (roi & image_rect);
  if (!mask.empty()) region &= DilatedBoundingBox(mask, 0);
  if (region.empty()) return set;
  const int m = options_.context_margin_px;
  const cv::Rect crop =
      cv::Rect(region.x - m, region.y - m, region.width + 2 * m, region.height + 2 * m) &
      image_rect;
  // Fixed scale so that every image is seen at the same scale; shrunk only if the crop would
  // not fit the network input.
  const double scale = std::min({options_.input_scale, static_cast<double>(kInputSize) / crop.width,
                                 static_cast<double>(kInputSize) / crop.height});
  const int scaled_w = static_cast<int>(std::lround(crop.width * scale));
  const int scaled_h = static_cast<int>(std::lround(crop.height * scale));
  if (scaled_w < 2 || scaled_h < 2) return set;
  const cv::Mat blob = MakeInputBlob(rgb(crop), scale);
  // Exact per-axis ratio of the resize (the lround above makes it differ from `scale` slightly).
  const double ratio_x = static_cast<double>(crop.width) / scaled_w;
  const double ratio_y = static_cast<double>(crop.height) / scaled_h;
  auto to_full = [&](int x, int y) {
    return cv::Point2f(static_cast<float>((x + 0.5) * ratio_x - 0.5 + crop.x),
                       static_cast<float>((y + 0.5) * ratio_y - 0.5 + crop.y));
  };
  // Network pixels whose full-resolution position lies in the region (and mask): keypoints
  // elsewhere (context band, reflected padding) are dropped before the top-k.
  // The mapping is separable, so the nearest full-resolution column / row is computed once per
  // network column / row.
  std::vector<int> column_u(static_cast<std::size_t>(scaled_w)),
      row_v(static_cast<std::size_t>(scaled_h));
  for (int x = 0; x < scaled_w; ++x) column_u[x] = static_cast<int>(std::lround(to_full(x, 0).x));
  for (int y = 0; y < scaled_h; ++y) row_v[y] = static_cast<int>(std::lround(to_full(0, y).y));
  cv::Mat valid = cv::Mat::zeros(kInputSize, kInputSize, CV_8UC1);
  for (int y = 0; y < scaled_h; ++y) {
    const int v = row_v[y];
    if (v < region.y || v >= region.y + region.height) continue;
    unsigned char* ok = valid.ptr<unsigned char>(y);
    const unsigned char* mask_row = mask.empty() ? nullptr : mask.ptr<unsigned char>(v);
    for (int x = 0; x < scaled_w; ++x) {
      const int u = column_u[x];
      if (u < region.x || u >= region.x + region.width) continue;
      if (mask_row != nullptr && mask_row[u] == 0) continue;
      ok[x] = 1;
    }
  }
  timing_.preprocess_ms = MsSince(t0);

  const auto t1 = std::chrono::steady_clock::now();
  const XFeatMaps maps = RunBackbone(blob);
  timing_.network_ms = MsSince(t1);

  const auto t2 = std::chrono::steady_clock::now();
  const XFeatKeypoints keypoints = ExtractXFeatKeypoints(maps, options_.detection, valid);
  const float size_px = static_cast<float>(8.0 * std::max(ratio_x, ratio_y));
  for (std::size_t k = 0; k < keypoints.size(); ++k) {
    const cv::Point2f p = to_full(keypoints.pixels[k].x, keypoints.pixels[k].y);
    set.keypoints.emplace_back(p, size_px, -1.0f, keypoints.scores[k], 0, -1);
  }
  set.descriptors = keypoints.descriptors;
  timing_.detection_ms = MsSince(t2);
  return set;
}

std::unique_ptr<XFeatExtractor> LoadXFeat(const std::string& weights_dir,
                                          const XFeatOptions& options) {
  return std::make_unique<XFeatExtractor>(weights_dir, options);
}

}  // namespace odil::perception
