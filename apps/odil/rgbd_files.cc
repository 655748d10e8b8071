#include "rgbd_files.h"

#include <cmath>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "odil/camera/image_io.h"
#include "odil/config/user_path.h"

namespace odil::app {

namespace {

std::string SizeText(const cv::Size& s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

void RequireFile(const std::string& path, const std::string& argument) {
  if (path.empty()) throw std::runtime_error(argument + ": no file given");
  const std::string problem = config::RegularFileProblem(path);
  if (problem == "does not exist")
    throw std::runtime_error(argument + ": " + path + ": no such file");
  if (!problem.empty())
    throw std::runtime_error(argument + ": " + config::ShownText(path) + " " + problem);
}

}  // namespace

camera::Intrinsics ParseIntrinsics(const std::string& text, int width, int height,
                                   const std::string& argument) {
  std::vector<double> values;
  std::stringstream stream(text);
  std::string item;
  while (std::getline(stream, item, ',')) {
    std::size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    // Trailing spaces are fine; anything else after the number is not.
    while (used < item.size() && item[used] == ' ') ++used;
    if (item.empty() || used != item.size() || !std::isfinite(v)) {
      throw std::invalid_argument(argument + ": '" + text +
                                  "': expected four numbers fx,fy,cx,cy (pixels), got '" + item +
                                  "'");
    }
    values.push_back(v);
  }
  if (values.size() != 4 || (!text.empty() && text.back() == ',')) {
    throw std::invalid_argument(argument + ": '" + text +
                                "': expected four comma-separated numbers fx,fy,cx,cy (pixels)");
  }
  camera::Intrinsics K;
  K.width = width;
  K.height = height;
  K.fx = values[0];
  K.fy = values[1];
  K.cx = values[2];
  K.cy = values[3];
  try {
    K.Validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(argument + ": '" + text + "' for a " +
                                SizeText(cv::Size(width, height)) + " image: " + e.what());
  }
  return K;
}

cv::Size ReadImageSize(const std::string& path, const std::string& argument) {
  RequireFile(path, argument);
  try {
    return camera::ReadPngSize(path);  // From the header: the pixels are decoded once, later.
  } catch (const std::exception& e) {
    throw std::runtime_error(argument + ": " + e.what());
  }
}

camera::RgbdFrame LoadRgbdFrame(const std::string& rgb_path, const std::string& rgb_argument,
                                const std::string& depth_path, const std::string& depth_argument,
                                const camera::Intrinsics& K, double depth_scale_m_per_unit) {
  if (!(depth_scale_m_per_unit > 0.0) || !std::isfinite(depth_scale_m_per_unit)) {
    throw std::invalid_argument("--depth-scale: must be a positive number of metres per unit");
  }
  RequireFile(rgb_path, rgb_argument);
  RequireFile(depth_path, depth_argument);
  camera::RgbdFrame frame;
  try {
    frame.rgb = camera::ReadRgbPng(rgb_path);
  } catch (const std::exception& e) {
    throw std::runtime_error(rgb_argument + ": " + e.what());
  }
  // ReadDepthPng rejects 8-bit and multi-channel files; say which argument was wrong.
  try {
    frame.depth_m = camera::ReadDepthPng(depth_path, 1.0 / depth_scale_m_per_unit);
  } catch (const std::exception& e) {
    throw std::runtime_error(depth_argument + ": " + e.what() +
                             " (expected a 16-bit single-channel depth PNG)");
  }
  if (frame.rgb.size() != frame.depth_m.size()) {
    throw std::runtime_error(depth_argument + ": " + depth_path + " is " +
                             SizeText(frame.depth_m.size()) + " but " + rgb_argument + " " +
                             rgb_path + " is " + SizeText(frame.rgb.size()) +
                             " (depth must be registered to the colour image)");
  }
  if (frame.rgb.cols != K.width || frame.rgb.rows != K.height) {
    throw std::invalid_argument(rgb_argument + ": " + rgb_path + " is " +
                                SizeText(frame.rgb.size()) + ", the intrinsics are for " +
                                SizeText(cv::Size(K.width, K.height)));
  }
  frame.intrinsics = K;
  return frame;
}

cv::Mat LoadMask(const std::string& path, const std::string& argument, cv::Size size) {
  RequireFile(path, argument);
  cv::Mat mask;
  try {
    mask = camera::ReadMaskPng(path);
  } catch (const std::exception& e) {
    throw std::runtime_error(argument + ": " + e.what());
  }
  if (mask.size() != size) {
    throw std::runtime_error(argument + ": " + path + " is " + SizeText(mask.size()) +
                             ", the images are " + SizeText(size));
  }
  if (cv::countNonZero(mask) == 0) {
    throw std::runtime_error(argument + ": " + path + " has no object pixels (all zero)");
  }
  return mask;
}

}  // namespace odil::app
