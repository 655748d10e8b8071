#include "odil/sim/textures.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>

namespace odil::sim {

TexturePattern TexturePatternFromString(const std::string& name) {
  if (name == "label") return TexturePattern::kLabel;
  if (name == "speckle") return TexturePattern::kSpeckle;
  if (name == "wood") return TexturePattern::kWood;
  if (name == "uniform") return TexturePattern::kUniform;
  if (name == "checker") return TexturePattern::kChecker;
  throw std::invalid_argument("unknown texture pattern '" + name +
                              "' (expected label, speckle, wood, uniform or checker)");
}

const char* ToString(TexturePattern pattern) {
  switch (pattern) {
    case TexturePattern::kLabel: return "label";
    case TexturePattern::kSpeckle: return "speckle";
    case TexturePattern::kWood: return "wood";
    case TexturePattern::kUniform: return "uniform";
    case TexturePattern::kChecker: return "checker";
  }
  return "?";
}

namespace {

using Rng = std::mt19937_64;

double Uniform(Rng& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}
int UniformInt(Rng& rng, int lo, int hi) {
  return std::uniform_int_distribution<int>(lo, hi)(rng);
}

cv::Scalar RandomColor(Rng& rng) {
  return cv::Scalar(UniformInt(rng, 0, 255), UniformInt(rng, 0, 255), UniformInt(rng, 0, 255));
}

cv::Scalar BaseColor(const TextureSpec& spec, Rng& rng) {
  if (spec.base_rgb[0] >= 0.0) {
    return cv::Scalar(255 * spec.base_rgb[0], 255 * spec.base_rgb[1], 255 * spec.base_rgb[2]);
  }
  return RandomColor(rng);
}

// Contrasting colour: far from `c` in brightness so that marks are visible.
cv::Scalar Contrast(const cv::Scalar& c, Rng& rng) {
  const double lum = 0.3 * c[0] + 0.59 * c[1] + 0.11 * c[2];
  const double target = lum > 128 ? Uniform(rng, 0, 70) : Uniform(rng, 185, 255);
  cv::Scalar r = RandomColor(rng);
  const double r_lum = 0.3 * r[0] + 0.59 * r[1] + 0.11 * r[2] + 1e-6;
  for (int i = 0; i < 3; ++i) r[i] = std::clamp(r[i] * target / r_lum, 0.0, 255.0);
  return r;
}

void AddNoise(cv::Mat& img, double sigma, Rng& rng) {
  cv::Mat noise(img.size(), CV_16SC3);
  cv::theRNG().state = rng();
  cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(sigma));
  cv::Mat tmp;
  img.convertTo(tmp, CV_16SC3);
  tmp += noise;
  tmp.convertTo(img, CV_8UC3);
}

void DrawLabel(cv::Mat& img, const cv::Scalar& base, Rng& rng) {
  const int w = img.cols, h = img.rows;
  // Coloured panels.
  for (int i = 0, n = UniformInt(rng, 2, 4); i < n; ++i) {
    cv::Point a(UniformInt(rng, 0, w - 1), UniformInt(rng, 0, h - 1));
    cv::Point b(a.x + UniformInt(rng, w / 6, w / 2), a.y + UniformInt(rng, h / 8, h / 3));
    cv::rectangle(img, a, b, RandomColor(rng), cv::FILLED, cv::LINE_AA);
  }
  // Logos: circles, rings and polygons.
  for (int i = 0, n = UniformInt(rng, 3, 7); i < n; ++i) {
    const cv::Point c(UniformInt(rng, 0, w - 1), UniformInt(rng, 0, h - 1));
    const int r = UniformInt(rng, std::max(3, w / 40), std::max(4, w / 8));
    const int thickness = UniformInt(rng, 0, 1) ? cv::FILLED : UniformInt(rng, 2, 6);
    if (UniformInt(rng, 0, 1)) {
      cv::circle(img, c, r, Contrast(base, rng), thickness, cv::LINE_AA);
    } else {
      std::vector<cv::Point> poly;
      for (int k = 0, m = UniformInt(rng, 3, 6); k < m; ++k) {
        const double ang = 2 * M_PI * k / m + Uniform(rng, -0.3, 0.3);
        poly.emplace_back(c.x + static_cast<int>(r * std::cos(ang)),
                          c.y + static_cast<int>(r * std::sin(ang)));
      }
      cv::fillPoly(img, std::vector<std::vector<cv::Point>>{poly}, Contrast(base, rng),
                   cv::LINE_AA);
    }
  }
  // Text-like glyph rows: random strings in Hershey fonts, the richest source of corners.
  static const char kGlyphs[] = "ABCDEFGHJKLMNPQRSTUVWXYZ0123456789#%&@+=";
  const int rows = UniformInt(rng, 4, 9);
  for (int r = 0; r < rows; ++r) {
    std::string text;
    for (int k = 0, m = UniformInt(rng, 4, 12); k < m; ++k) {
      text += UniformInt(rng, 0, 5) == 0 ? ' ' : kGlyphs[UniformInt(rng, 0, sizeof(kGlyphs) - 2)];
    }
    const double scale = Uniform(rng, 0.4, 1.3) * w / 256.0;
    const cv::Point org(UniformInt(rng, 0, w / 3), (r + 1) * h / (rows + 1) + UniformInt(rng, -5, 5));
    cv::putText(img, text, org, UniformInt(rng, 0, 7), scale, Contrast(base, rng),
                std::max(1, static_cast<int>(scale * 2)), cv::LINE_AA);
  }
  // Lines and a barcode.
  for (int i = 0, n = UniformInt(rng, 2, 5); i < n; ++i) {
    cv::line(img, {UniformInt(rng, 0, w), UniformInt(rng, 0, h)},
             {UniformInt(rng, 0, w), UniformInt(rng, 0, h)}, Contrast(base, rng),
             UniformInt(rng, 1, 4), cv::LINE_AA);
  }
  const int bx = UniformInt(rng, 0, w * 2 / 3), by = UniformInt(rng, 0, h * 3 / 4);
  for (int x = bx; x < bx + w / 4; x += UniformInt(rng, 2, 5)) {
    cv::line(img, {x, by}, {x, by + h / 10}, cv::Scalar(20, 20, 20), UniformInt(rng, 1, 2));
  }
}

void DrawSpeckle(cv::Mat& img, const cv::Scalar& base, Rng& rng) {
  const int n = img.cols * img.rows / 60;
  for (int i = 0; i < n; ++i) {
    const cv::Point c(UniformInt(rng, 0, img.cols - 1), UniformInt(rng, 0, img.rows - 1));
    const int r = UniformInt(rng, 1, std::max(2, img.cols / 50));
    cv::Scalar col = base;
    const double k = Uniform(rng, 0.4, 1.6);
    for (int j = 0; j < 3; ++j) col[j] = std::clamp(col[j] * k, 0.0, 255.0);
    cv::circle(img, c, r, col, cv::FILLED, cv::LINE_AA);
  }
}

void DrawWood(cv::Mat& img, const cv::Scalar& base, Rng& rng) {
  const double freq = Uniform(rng, 0.03, 0.08), phase = Uniform(rng, 0, 6.28);
  const double wobble = Uniform(rng, 5.0, 20.0);
  for (int y = 0; y < img.rows; ++y) {
    auto* row = img.ptr<cv::Vec3b>(y);
    for (int x = 0; x < img.cols; ++x) {
      const double s = std::sin(freq * (y + wobble * std::sin(0.02 * x + phase)) + phase);
      const double k = 0.85 + 0.15 * s;
      for (int j = 0; j < 3; ++j) row[x][j] = cv::saturate_cast<uchar>(base[j] * k);
    }
  }
  for (int i = 0, n = img.rows / 3; i < n; ++i) {  // Grain streaks.
    const int y = UniformInt(rng, 0, img.rows - 1), x = UniformInt(rng, 0, img.cols - 1);
    cv::line(img, {x, y}, {x + UniformInt(rng, 10, img.cols / 3), y + UniformInt(rng, -2, 2)},
             base * Uniform(rng, 0.6, 0.8), 1, cv::LINE_AA);
  }
}

void DrawChecker(cv::Mat& img, const cv::Scalar& base, Rng& rng) {
  const cv::Scalar other = Contrast(base, rng);
  const int cell = std::max(4, img.cols / 8);
  for (int y = 0; y < img.rows; y += cell) {
    for (int x = 0; x < img.cols; x += cell) {
      if (((x / cell) + (y / cell)) % 2) {
        cv::rectangle(img, {x, y}, {x + cell - 1, y + cell - 1}, other, cv::FILLED);
      }
    }
  }
}

}  // namespace

cv::Mat GenerateTexture(const TextureSpec& spec) {
  if (spec.width_px < 8 || spec.height_px < 8 || spec.width_px > 4096 || spec.height_px > 4096) {
    throw std::invalid_argument("texture size must be within 8..4096 pixels");
  }
  Rng rng(spec.seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(spec.pattern));
  const cv::Scalar base = BaseColor(spec, rng);
  cv::Mat img(spec.height_px, spec.width_px, CV_8UC3, base);
  switch (spec.pattern) {
    case TexturePattern::kLabel:
      DrawLabel(img, base, rng);
      AddNoise(img, 3.0, rng);
      break;
    case TexturePattern::kSpeckle:
      DrawSpeckle(img, base, rng);
      break;
    case TexturePattern::kWood:
      DrawWood(img, base, rng);
      AddNoise(img, 2.0, rng);
      break;
    case TexturePattern::kUniform:
      AddNoise(img, 1.5, rng);
      break;
    case TexturePattern::kChecker:
      DrawChecker(img, base, rng);
      break;
  }
  return img;  // Colours were drawn as RGB triples throughout.
}

bool LooksTheSameWhateverTheSeed(const TextureSpec& spec) {
  return spec.pattern == TexturePattern::kUniform && spec.base_rgb[0] >= 0.0;
}

cv::Vec3d LookalikeColour(const cv::Vec3d& rgb) {
  // HSV by hand: cv::cvtColor converts 8-bit or float32 images only, and the colours here are
  // doubles that the tests compare to 1e-12.
  const double v = std::max({rgb[0], rgb[1], rgb[2]});
  const double lo = std::min({rgb[0], rgb[1], rgb[2]});
  const double chroma = v - lo;
  const double s = v > 0.0 ? chroma / v : 0.0;
  if (s < 0.2) {
    const double dv = v < 0.5 ? 0.45 : -0.45;
    return {std::clamp(rgb[0] + dv, 0.0, 1.0), std::clamp(rgb[1] + dv, 0.0, 1.0),
            std::clamp(rgb[2] + dv, 0.0, 1.0)};
  }
  double h_deg;  // Hue of the colour, [0, 360).
  if (v == rgb[0]) {
    h_deg = 60.0 * std::fmod((rgb[1] - rgb[2]) / chroma + 6.0, 6.0);
  } else if (v == rgb[1]) {
    h_deg = 60.0 * ((rgb[2] - rgb[0]) / chroma + 2.0);
  } else {
    h_deg = 60.0 * ((rgb[0] - rgb[1]) / chroma + 4.0);
  }
  h_deg = std::fmod(h_deg + 150.0, 360.0);
  // Back to RGB with the same value and saturation.
  const double sector = h_deg / 60.0;
  const double x = chroma * (1.0 - std::abs(std::fmod(sector, 2.0) - 1.0));
  cv::Vec3d out;
  switch (static_cast<int>(sector)) {
    case 0:
      out = {chroma, x, 0.0};
      break;
    case 1:
      out = {x, chroma, 0.0};
      break;
    case 2:
      out = {0.0, chroma, x};
      break;
    case 3:
      out = {0.0, x, chroma};
      break;
    case 4:
      out = {x, 0.0, chroma};
      break;
    default:
      out = {chroma, 0.0, x};
      break;
  }
  return out + cv::Vec3d(lo, lo, lo);
}

std::vector<unsigned char> EncodePng(const cv::Mat& rgb) {
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<unsigned char> png;
  // Stored, not compressed: the bytes only go to MuJoCo's decoder in memory, and deflate was
  // the largest part of building a world (level 1 took ~0.4 s of sim render's 2.1 s).
  if (!cv::imencode(".png", bgr, png, {cv::IMWRITE_PNG_COMPRESSION, 0})) {
    throw std::runtime_error("PNG encoding failed");
  }
  return png;
}

}  // namespace odil::sim
