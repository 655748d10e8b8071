#include "odil/camera/image_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "odil/camera/rgbd_frame.h"

namespace odil::camera {
namespace {

[[noreturn]] void Fail(const char* function, const std::string& path, const std::string& what) {
  throw std::runtime_error(std::string(function) + "('" + path + "'): " + what);
}

bool HasPngExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".png";
}

void Write(const char* function, const std::string& path, const cv::Mat& image) {
  if (!HasPngExtension(path)) Fail(function, path, "the file name must end in .png");
  bool ok = false;
  try {
    ok = cv::imwrite(path, image);
  } catch (const cv::Exception& e) {
    Fail(function, path, std::string("OpenCV could not encode the image: ") + e.what());
  }
  if (!ok) {
    const std::filesystem::path parent = std::filesystem::path(path).parent_path();
    std::error_code ec;  // The non-throwing overload: a bad path must not escape as another error.
    if (!parent.empty() && !std::filesystem::is_directory(parent, ec)) {
      Fail(function, path, "directory '" + parent.string() + "' does not exist");
    }
    Fail(function, path, "could not write the file (permissions or disk space?)");
  }
}

std::uint32_t BigEndian32(const unsigned char* bytes) {
  return (std::uint32_t{bytes[0]} << 24) | (std::uint32_t{bytes[1]} << 16) |
         (std::uint32_t{bytes[2]} << 8) | std::uint32_t{bytes[3]};
}

// The size a PNG declares, from its signature and IHDR chunk (which the PNG specification puts
// first), checked before anything is decoded: OpenCV would otherwise hand any format it knows
// to its decoder (a JPEG named .png loads, lossy) and allocate whatever a header declares, up
// to 2^30 pixels, before the caller could compare the size with the intrinsics.
cv::Size CheckedPngSize(const char* function, const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) Fail(function, path, "file does not exist");
  if (!std::filesystem::is_regular_file(path, ec)) Fail(function, path, "not a regular file");
  // Signature (8 bytes), then the IHDR chunk: length 13 (4), type "IHDR" (4), width (4), height
  // (4).
  constexpr unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  unsigned char head[24] = {};
  std::ifstream in(path, std::ios::binary);
  in.read(reinterpret_cast<char*>(head), sizeof(head));
  const std::streamsize got = in ? static_cast<std::streamsize>(sizeof(head)) : in.gcount();
  if (got < 8 || !std::equal(kSignature, kSignature + 8, head)) {
    Fail(function, path, "not a PNG file (it does not start with the PNG signature)");
  }
  if (got < static_cast<std::streamsize>(sizeof(head)) || BigEndian32(head + 8) != 13 ||
      !std::equal(head + 12, head + 16, "IHDR")) {
    Fail(function, path, "could not be decoded as an image (no PNG header chunk)");
  }
  const std::uint32_t width = BigEndian32(head + 16);
  const std::uint32_t height = BigEndian32(head + 20);
  if (width == 0 || height == 0 || width > kMaxPngSide || height > kMaxPngSide ||
      std::uint64_t{width} * height > kMaxPngPixels) {
    Fail(function, path,
         "the PNG declares " + std::to_string(width) + "x" + std::to_string(height) +
             " pixels, beyond what odil reads (" + std::to_string(kMaxPngSide) + " per side, " +
             std::to_string(kMaxPngPixels) + " in all)");
  }
  return cv::Size(static_cast<int>(width), static_cast<int>(height));
}

// Reads with IMREAD_UNCHANGED so the caller can check bit depth and channel count itself
// (the default flag would silently convert a 16-bit depth PNG to 8-bit colour).
cv::Mat Read(const char* function, const std::string& path) {
  const cv::Size declared = CheckedPngSize(function, path);
  cv::Mat image;
  try {
    image = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    Fail(function, path, std::string("OpenCV could not decode the file: ") + e.what());
  }
  if (image.empty()) Fail(function, path, "could not be decoded as an image");
  if (image.size() != declared) Fail(function, path, "decoded size differs from the PNG header");
  return image;
}

void RequireType(const char* function, const std::string& path, const cv::Mat& image, int type,
                 const char* expected) {
  if (image.type() != type) {
    Fail(function, path, std::string("expected ") + expected + ", got " + DescribeType(image));
  }
}

}  // namespace

cv::Size ReadPngSize(const std::string& path) { return CheckedPngSize("ReadPngSize", path); }

void WriteRgbPng(const std::string& path, const cv::Mat& rgb) {
  if (rgb.empty()) Fail("WriteRgbPng", path, "the image is empty");
  RequireType("WriteRgbPng", path, rgb, CV_8UC3, "an 8-bit 3-channel RGB image");
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  Write("WriteRgbPng", path, bgr);
}

cv::Mat ReadRgbPng(const std::string& path) {
  const cv::Mat bgr = Read("ReadRgbPng", path);
  RequireType("ReadRgbPng", path, bgr, CV_8UC3, "an 8-bit 3-channel colour PNG");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

void WriteDepthPng(const std::string& path, const cv::Mat& depth_m, double units_per_m) {
  const char* f = "WriteDepthPng";
  if (!(std::isfinite(units_per_m) && units_per_m > 0.0)) {
    Fail(f, path, "units_per_m must be finite and > 0, got " + std::to_string(units_per_m));
  }
  if (depth_m.empty()) Fail(f, path, "the depth image is empty");
  RequireType(f, path, depth_m, CV_32FC1, "a CV_32FC1 depth image in metres");
  constexpr double kMaxUnits = 65535.0;
  cv::Mat units(depth_m.size(), CV_16UC1);
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* z = depth_m.ptr<float>(v);
    std::uint16_t* out = units.ptr<std::uint16_t>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      const double x = static_cast<double>(z[u]) * units_per_m;
      if (!(std::isfinite(x) && x >= 0.0) || x >= kMaxUnits + 0.5 || (x > 0.0 && x < 0.5)) {
        std::ostringstream os;
        os << "depth " << z[u] << " m at pixel (u=" << u << ", v=" << v << ") ";
        if (!std::isfinite(x) || x < 0.0) {
          os << "is not a finite non-negative value (invalid depth must be stored as 0)";
        } else if (x > 0.0 && x < 0.5) {
          os << "is below half a unit (" << 0.5 / units_per_m
             << " m) and would be written as invalid 0";
        } else {
          os << "exceeds the 16-bit range, " << kMaxUnits / units_per_m
             << " m at units_per_m = " << units_per_m;
        }
        Fail(f, path, os.str());
      }
      out[u] = static_cast<std::uint16_t>(x + 0.5);
    }
  }
  Write(f, path, units);
}

cv::Mat ReadDepthPng(const std::string& path, double units_per_m) {
  const char* f = "ReadDepthPng";
  if (!(std::isfinite(units_per_m) && units_per_m > 0.0)) {
    Fail(f, path, "units_per_m must be finite and > 0, got " + std::to_string(units_per_m));
  }
  const cv::Mat units = Read(f, path);
  RequireType(f, path, units, CV_16UC1,
              "a 16-bit single-channel depth PNG (is this an RGB image or a mask?)");
  cv::Mat depth_m;
  units.convertTo(depth_m, CV_32FC1, 1.0 / units_per_m);
  return depth_m;
}

void WriteMaskPng(const std::string& path, const cv::Mat& mask) {
  if (mask.empty()) Fail("WriteMaskPng", path, "the mask is empty");
  RequireType("WriteMaskPng", path, mask, CV_8UC1, "a CV_8UC1 mask");
  cv::Mat binary;
  cv::compare(mask, 0, binary, cv::CMP_NE);  // 255 where nonzero
  Write("WriteMaskPng", path, binary);
}

cv::Mat ReadMaskPng(const std::string& path) {
  const cv::Mat mask = Read("ReadMaskPng", path);
  RequireType("ReadMaskPng", path, mask, CV_8UC1, "an 8-bit single-channel mask PNG");
  return mask;
}

}  // namespace odil::camera
