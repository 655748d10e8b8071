#include "odil/perception/lighterglue.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <unsupported/Eigen/SpecialFunctions>

#include "odil/config/user_path.h"
#include "odil/geometry/check.h"
#include "odil/perception/onnx_weights.h"

namespace odil::perception {
namespace {

constexpr int kInputDim = 64;  // XFeat descriptor length.

using RowVectorXf = Eigen::RowVectorXf;

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

struct Linear {
  RowMatrixXf W;  // in x out (the ONNX MatMul's right operand: y = x W + b).
  RowVectorXf b;
  RowMatrixXf operator()(const RowMatrixXf& x) const {
    RowMatrixXf y = x * W;
    y.rowwise() += b;
    return y;
  }
};

// Linear(2d, 2d) -> LayerNorm -> GELU (exact, erf) -> Linear(2d, d): LightGlue's message MLP.
struct Mlp {
  Linear in, out;
  RowVectorXf norm_weight, norm_bias;
  float epsilon = 1e-5f;
  RowMatrixXf operator()(const RowMatrixXf& x) const {
    RowMatrixXf h = in(x);
    const Eigen::Index n = h.cols();
    for (Eigen::Index r = 0; r < h.rows(); ++r) {
      auto row = h.row(r);
      const float mean = row.sum() / static_cast<float>(n);
      row.array() -= mean;
      const float var = row.squaredNorm() / static_cast<float>(n);
      row *= 1.0f / std::sqrt(var + epsilon);
    }
    h.array().rowwise() *= norm_weight.array();
    h.rowwise() += norm_bias;
    h = (0.5f * h.array() * (1.0f + (h.array() * static_cast<float>(M_SQRT1_2)).erf())).matrix();
    return out(h);
  }
};

struct SelfBlock {
  Linear qkv, out;
  Mlp mlp;
};
struct CrossBlock {
  Linear qk, v, out;
  Mlp mlp;
};

// Row-wise softmax in place (max subtracted first, as every softmax implementation does).
void SoftmaxRows(RowMatrixXf* s) {
  const Eigen::VectorXf max = s->rowwise().maxCoeff();
  s->colwise() -= max;
  *s = s->array().exp().matrix();
  const Eigen::VectorXf sum = s->rowwise().sum();
  s->array().colwise() /= sum.array();
}

// log σ(z), stable for large |z| (the graph's Log(Sigmoid(z)) agrees wherever σ(z) is normal).
float LogSigmoid(float z) {
  return z >= 0 ? -std::log1p(std::exp(-z)) : z - std::log1p(std::exp(z));
}

}  // namespace

struct LighterGlueMatcher::Weights {
  int dim = 96;
  Linear input_proj;
  RowMatrixXf Wr;  // 2 x dim/2 positional frequencies (no bias).
  std::vector<SelfBlock> self_blocks;
  std::vector<CrossBlock> cross_blocks;
  Linear final_proj, matchability;
};

void LighterGlueOptions::Validate() const {
  if (!(min_score >= 0.0 && min_score < 1.0)) {
    throw std::invalid_argument("LighterGlueOptions.min_score: must be in [0, 1)");
  }
}

namespace {

// The weights of a MatMul are anonymous initializers ("onnx::MatMul_986"); the node's output
// name says which module it belongs to ("/net/transformers.0/self_attn/Wqkv/MatMul_output_0").
// This maps module path -> weight name from the graph itself.
std::map<std::string, std::string> MatMulWeights(const onnx::Model& model) {
  std::map<std::string, std::string> weights;
  const std::string suffix = "/MatMul_output_0";
  for (const onnx::Node& node : model.nodes) {
    if (node.op_type != "MatMul" || node.inputs.size() != 2 || node.outputs.size() != 1) continue;
    if (model.initializers.count(node.inputs[1]) == 0) continue;
    const std::string& out = node.outputs[0];
    if (out.size() <= suffix.size() ||
        out.compare(out.size() - suffix.size(), suffix.size(), suffix) != 0) {
      continue;
    }
    weights.emplace(out.substr(0, out.size() - suffix.size()), node.inputs[1]);
  }
  return weights;
}

RowMatrixXf ToMatrix(const onnx::Tensor& t) {
  const Eigen::Index rows = t.dims.size() == 2 ? t.dims[0] : 1;
  const Eigen::Index cols = t.dims.empty() ? 1 : t.dims.back();
  return Eigen::Map<const RowMatrixXf>(t.floats.data(), rows, cols);
}

}  // namespace

LighterGlueMatcher::LighterGlueMatcher(const std::string& weights_dir,
                                       const LighterGlueOptions& options)
    : options_(options) {
  options_.Validate();
  const std::string path = (std::filesystem::path(weights_dir) / kLighterGlueFile).string();
  const std::string problem = config::RegularFileProblem(path);
  if (!problem.empty()) {
    throw std::invalid_argument(config::ShownText(path) + ": LighterGlue weights: " + problem +
                                " (download " + std::string(kLighterGlueFile) +
                                " separately and pass its directory as the weights directory)");
  }
  const onnx::Model model = onnx::LoadModel(path);
  const auto matmul = MatMulWeights(model);
  auto weight = [&](const std::string& module, std::int64_t in, std::int64_t out) {
    const auto it = matmul.find(module);
    if (it == matmul.end()) {
      throw std::invalid_argument(path + ": not LighterGlue: no MatMul for module '" + module +
                                  "'");
    }
    return ToMatrix(model.FloatTensor(it->second, {in, out}));
  };
  auto bias = [&](const std::string& name, std::int64_t n) -> RowVectorXf {
    return ToMatrix(model.FloatTensor(name, {n}));
  };

  auto w = std::make_unique<Weights>();
  const int d = w->dim;
  // One attention head of d: the graph reshapes Wqkv's output to (1, N, heads, head_dim, 3),
  // i.e. q, k, v interleaved per component. Check that rather than assume it.
  bool found_qkv_shape = false;
  for (const onnx::Node& node : model.nodes) {
    if (node.op_type != "Reshape" || node.inputs.size() != 2) continue;
    if (node.inputs[0].find("self_attn/Wqkv") == std::string::npos) continue;
    const onnx::Tensor* shape = model.FindTensor(node.inputs[1]);
    if (shape == nullptr || shape->ints.size() != 5 || shape->ints[2] != 1 || shape->ints[3] != d ||
        shape->ints[4] != 3) {
      throw std::invalid_argument(path + ": not the 1-head, 96-D LighterGlue (Wqkv reshape)");
    }
    found_qkv_shape = true;
  }
  if (!found_qkv_shape) throw std::invalid_argument(path + ": not LighterGlue (no Wqkv reshape)");
  float epsilon = 1e-5f;
  for (const onnx::Node& node : model.nodes) {
    if (node.op_type != "LayerNormalization") continue;
    if (const onnx::Attribute* e = node.attribute("epsilon"); e != nullptr && e->f) epsilon = *e->f;
    break;
  }

  w->input_proj = {weight("/net/input_proj", kInputDim, d), bias("net.input_proj.bias", d)};
  w->Wr = weight("/net/posenc/Wr", 2, d / 2);
  int layers = 0;
  while (model.FindTensor("net.transformers." + std::to_string(layers) + ".self_attn.Wqkv.bias")) {
    ++layers;
  }
  if (layers == 0) throw std::invalid_argument(path + ": not LighterGlue (no transformer layers)");
  auto mlp = [&](const std::string& module, const std::string& prefix) {
    Mlp m;
    m.in = {weight(module + "/ffn/ffn.0", 2 * d, 2 * d), bias(prefix + ".ffn.0.bias", 2 * d)};
    m.norm_weight = bias(prefix + ".ffn.1.weight", 2 * d);
    m.norm_bias = bias(prefix + ".ffn.1.bias", 2 * d);
    m.out = {weight(module + "/ffn/ffn.3", 2 * d, d), bias(prefix + ".ffn.3.bias", d)};
    m.epsilon = epsilon;
    return m;
  };
  for (int l = 0; l < layers; ++l) {
    const std::string module = "/net/transformers." + std::to_string(l);
    const std::string prefix = "net.transformers." + std::to_string(l);
    SelfBlock s;
    s.qkv = {weight(module + "/self_attn/Wqkv", d, 3 * d),
             bias(prefix + ".self_attn.Wqkv.bias", 3 * d)};
    s.out = {weight(module + "/self_attn/out_proj", d, d),
             bias(prefix + ".self_attn.out_proj.bias", d)};
    s.mlp = mlp(module + "/self_attn", prefix + ".self_attn");
    w->self_blocks.push_back(std::move(s));
    CrossBlock c;
    c.qk = {weight(module + "/cross_attn/to_qk", d, d), bias(prefix + ".cross_attn.to_qk.bias", d)};
    c.v = {weight(module + "/cross_attn/to_v", d, d), bias(prefix + ".cross_attn.to_v.bias", d)};
    c.out = {weight(module + "/cross_attn/to_out", d, d),
             bias(prefix + ".cross_attn.to_out.bias", d)};
    c.mlp = mlp(module + "/cross_attn", prefix + ".cross_attn");
    w->cross_blocks.push_back(std::move(c));
  }
  // The assignment head the graph uses: the one after the last exported layer.
  const std::string head = "log_assignment." + std::to_string(layers - 1);
  w->final_proj = {weight("/net/" + head + "/final_proj", d, d),
                   bias("net." + head + ".final_proj.bias", d)};
  w->matchability = {weight("/net/" + head + "/matchability", d, 1),
                     bias("net." + head + ".matchability.bias", 1)};
  weights_ = std::move(w);
}

LighterGlueMatcher::~LighterGlueMatcher() = default;

int LighterGlueMatcher::num_layers() const {
  return static_cast<int>(weights_->self_blocks.size());
}

RowMatrixXf LighterGlueMatcher::NormalizeKeypoints(const std::vector<cv::KeyPoint>& keypoints,
                                                   const cv::Size& image_size) {
  RowMatrixXf p(static_cast<Eigen::Index>(keypoints.size()), 2);
  for (std::size_t k = 0; k < keypoints.size(); ++k) {
    p(static_cast<Eigen::Index>(k), 0) = keypoints[k].pt.x;
    p(static_cast<Eigen::Index>(k), 1) = keypoints[k].pt.y;
  }
  float w = static_cast<float>(image_size.width), h = static_cast<float>(image_size.height);
  if (w <= 0 || h <= 0) {
    // No image size: LightGlue's fallback, the keypoints' own extent.
    if (keypoints.empty()) return p;
    w = 1.0f + p.col(0).maxCoeff() - p.col(0).minCoeff();
    h = 1.0f + p.col(1).maxCoeff() - p.col(1).minCoeff();
  }
  const float scale = std::max(w, h) / 2.0f;
  p.col(0).array() = (p.col(0).array() - w / 2.0f) / scale;
  p.col(1).array() = (p.col(1).array() - h / 2.0f) / scale;
  return p;
}

std::vector<Match> LighterGlueMatcher::MatchNormalized(const RowMatrixXf& kpts0,
                                                       const RowMatrixXf& desc0,
                                                       const RowMatrixXf& kpts1,
                                                       const RowMatrixXf& desc1) const {
  ODIL_CHECK(kpts0.cols() == 2 && kpts1.cols() == 2 && desc0.cols() == kInputDim &&
                 desc1.cols() == kInputDim && kpts0.rows() == desc0.rows() &&
                 kpts1.rows() == desc1.rows(),
             "LighterGlueMatcher::MatchNormalized: shapes");
  if (kpts0.rows() == 0 || kpts1.rows() == 0) return {};
  const Weights& w = *weights_;
  const int d = w.dim;
  // q and k are each scaled by d^-1/4 before their product, as the graph does (= 1/sqrt(d)).
  const float qk_scale = 1.0f / std::sqrt(std::sqrt(static_cast<float>(d)));

  const auto t0 = std::chrono::steady_clock::now();
  RowMatrixXf x0 = w.input_proj(desc0), x1 = w.input_proj(desc1);
  // Rotary encoding: angle_i = p · Wr_i; component pairs (2i, 2i+1) of q and k are rotated by it.
  const RowMatrixXf angles0 = kpts0 * w.Wr, angles1 = kpts1 * w.Wr;
  const RowMatrixXf cos0 = angles0.array().cos(), sin0 = angles0.array().sin();
  const RowMatrixXf cos1 = angles1.array().cos(), sin1 = angles1.array().sin();
  timing_.encoding_ms = MsSince(t0);

  auto rotate = [d](RowMatrixXf* t, const RowMatrixXf& c, const RowMatrixXf& s) {
    for (int i = 0; i < d / 2; ++i) {
      const Eigen::VectorXf a = t->col(2 * i), b = t->col(2 * i + 1);
      t->col(2 * i) = a.cwiseProduct(c.col(i)) - b.cwiseProduct(s.col(i));
      t->col(2 * i + 1) = b.cwiseProduct(c.col(i)) + a.cwiseProduct(s.col(i));
    }
  };
  auto self_attention = [&](const SelfBlock& block, const RowMatrixXf& x, const RowMatrixXf& c,
                            const RowMatrixXf& s) {
    const RowMatrixXf qkv = block.qkv(x);
    const Eigen::Index n = x.rows();
    RowMatrixXf q(n, d), k(n, d), v(n, d);
    for (int j = 0; j < d; ++j) {  // Interleaved (.., head_dim, 3) layout.
      q.col(j) = qkv.col(3 * j);
      k.col(j) = qkv.col(3 * j + 1);
      v.col(j) = qkv.col(3 * j + 2);
    }
    rotate(&q, c, s);
    rotate(&k, c, s);
    q *= qk_scale;
    k *= qk_scale;
    RowMatrixXf attention = q * k.transpose();
    SoftmaxRows(&attention);
    const RowMatrixXf message = block.out(attention * v);
    RowMatrixXf joined(n, 2 * d);
    joined << x, message;
    return RowMatrixXf(x + block.mlp(joined));
  };

  const auto t1 = std::chrono::steady_clock::now();
  for (std::size_t l = 0; l < w.self_blocks.size(); ++l) {
    x0 = self_attention(w.self_blocks[l], x0, cos0, sin0);
    x1 = self_attention(w.self_blocks[l], x1, cos1, sin1);
    // Cross attention, both directions from one similarity matrix: image 0 attends over the
    // rows' softmax, image 1 over the columns'.
    const CrossBlock& block = w.cross_blocks[l];
    const RowMatrixXf qk0 = block.qk(x0) * qk_scale, qk1 = block.qk(x1) * qk_scale;
    const RowMatrixXf v0 = block.v(x0), v1 = block.v(x1);
    RowMatrixXf sim01 = qk0 * qk1.transpose();
    RowMatrixXf sim10 = sim01.transpose();
    SoftmaxRows(&sim01);
    SoftmaxRows(&sim10);
    const RowMatrixXf m0 = block.out(sim01 * v1), m1 = block.out(sim10 * v0);
    RowMatrixXf joined0(x0.rows(), 2 * d), joined1(x1.rows(), 2 * d);
    joined0 << x0, m0;
    joined1 << x1, m1;
    x0 += block.mlp(joined0);
    x1 += block.mlp(joined1);
  }
  timing_.layers_ms = MsSince(t1);

  // Assignment: double log-softmax of the similarity plus both keypoints' log-matchability.
  const auto t2 = std::chrono::steady_clock::now();
  const float proj_scale = std::sqrt(std::sqrt(static_cast<float>(d)));
  const RowMatrixXf md0 = w.final_proj(x0) / proj_scale, md1 = w.final_proj(x1) / proj_scale;
  const RowMatrixXf sim = md0 * md1.transpose();
  const RowMatrixXf z0 = w.matchability(x0), z1 = w.matchability(x1);
  const Eigen::Index n0 = sim.rows(), n1 = sim.cols();
  const Eigen::VectorXf row_max = sim.rowwise().maxCoeff();
  const Eigen::RowVectorXf col_max = sim.colwise().maxCoeff();
  const Eigen::VectorXf row_lse =
      row_max.array() + (sim.colwise() - row_max).array().exp().rowwise().sum().log();
  const Eigen::RowVectorXf col_lse =
      col_max.array() + (sim.rowwise() - col_max).array().exp().colwise().sum().log();
  RowMatrixXf scores = 2.0f * sim;
  scores.colwise() -= row_lse;
  scores.rowwise() -= col_lse;
  for (Eigen::Index i = 0; i < n0; ++i) scores.row(i).array() += LogSigmoid(z0(i, 0));
  for (Eigen::Index j = 0; j < n1; ++j) scores.col(j).array() += LogSigmoid(z1(j, 0));

  std::vector<Eigen::Index> best1(static_cast<std::size_t>(n0)),
      best0(static_cast<std::size_t>(n1));
  for (Eigen::Index i = 0; i < n0; ++i) scores.row(i).maxCoeff(&best1[static_cast<std::size_t>(i)]);
  for (Eigen::Index j = 0; j < n1; ++j) scores.col(j).maxCoeff(&best0[static_cast<std::size_t>(j)]);
  std::vector<perception::Match> matches;
  for (Eigen::Index i = 0; i < n0; ++i) {
    const Eigen::Index j = best1[static_cast<std::size_t>(i)];
    if (best0[static_cast<std::size_t>(j)] != i) continue;
    matches.push_back({static_cast<int>(i), static_cast<int>(j), std::exp(scores(i, j))});
  }
  timing_.assignment_ms = MsSince(t2);
  return matches;
}

std::vector<Match> LighterGlueMatcher::Match(const FeatureSet& a, const FeatureSet& b) const {
  if (a.empty() || b.empty()) return {};
  for (const FeatureSet* set : {&a, &b}) {
    if (set->descriptors.type() != CV_32F || set->descriptors.cols != kInputDim ||
        set->descriptors.rows != static_cast<int>(set->size())) {
      throw std::invalid_argument(
          "LighterGlueMatcher: descriptors must be N x 64 CV_32F (XFeat features)");
    }
  }
  auto descriptors = [](const cv::Mat& m) {
    const cv::Mat c = m.isContinuous() ? m : m.clone();
    return RowMatrixXf(Eigen::Map<const RowMatrixXf>(c.ptr<float>(), c.rows, c.cols));
  };
  std::vector<perception::Match> all =
      MatchNormalized(NormalizeKeypoints(a.keypoints, a.image_size), descriptors(a.descriptors),
                      NormalizeKeypoints(b.keypoints, b.image_size), descriptors(b.descriptors));
  std::vector<perception::Match> kept;
  for (const perception::Match& m : all) {
    if (m.score > options_.min_score) kept.push_back(m);
  }
  return kept;
}

std::unique_ptr<LighterGlueMatcher> LoadLighterGlue(const std::string& weights_dir,
                                                    const LighterGlueOptions& options) {
  return std::make_unique<LighterGlueMatcher>(weights_dir, options);
}

void XFeatMnnOptions::Validate() const {
  if (!(min_cossim >= -1.0 && min_cossim < 1.0)) {
    throw std::invalid_argument("XFeatMnnOptions.min_cossim: must be in [-1, 1)");
  }
}

XFeatMnnMatcher::XFeatMnnMatcher(const XFeatMnnOptions& options) : options_(options) {
  options_.Validate();
}

std::vector<Match> XFeatMnnMatcher::Match(const FeatureSet& a, const FeatureSet& b) const {
  if (a.empty() || b.empty()) return {};
  if (a.descriptors.type() != CV_32F || b.descriptors.type() != CV_32F ||
      a.descriptors.cols != b.descriptors.cols) {
    throw std::invalid_argument("XFeatMnnMatcher: descriptors must be CV_32F of equal length");
  }
  const cv::Mat da = a.descriptors.isContinuous() ? a.descriptors : a.descriptors.clone();
  const cv::Mat db = b.descriptors.isContinuous() ? b.descriptors : b.descriptors.clone();
  const Eigen::Map<const RowMatrixXf> A(da.ptr<float>(), da.rows, da.cols);
  const Eigen::Map<const RowMatrixXf> B(db.ptr<float>(), db.rows, db.cols);
  const RowMatrixXf sim = A * B.transpose();
  std::vector<Eigen::Index> best_b(static_cast<std::size_t>(sim.rows()));
  std::vector<Eigen::Index> best_a(static_cast<std::size_t>(sim.cols()));
  for (Eigen::Index i = 0; i < sim.rows(); ++i)
    sim.row(i).maxCoeff(&best_b[static_cast<std::size_t>(i)]);
  for (Eigen::Index j = 0; j < sim.cols(); ++j)
    sim.col(j).maxCoeff(&best_a[static_cast<std::size_t>(j)]);
  const double floor = std::max(options_.min_cossim, 0.0);
  std::vector<perception::Match> matches;
  for (Eigen::Index i = 0; i < sim.rows(); ++i) {
    const Eigen::Index j = best_b[static_cast<std::size_t>(i)];
    if (best_a[static_cast<std::size_t>(j)] != i) continue;
    const double c = sim(i, j);
    if (c <= options_.min_cossim) continue;
    const double score = std::clamp((c - floor) / (1.0 - floor), 1e-6, 1.0);
    matches.push_back({static_cast<int>(i), static_cast<int>(j), static_cast<float>(score)});
  }
  return matches;
}

}  // namespace odil::perception
