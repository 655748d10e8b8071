#pragma once
// Loading a user's RGB-D frame from PNG files (`odil pose`, `odil bench realdata`): errors are
// user input errors, so every message names the command-line argument and the file.

#include <opencv2/core.hpp>
#include <string>

#include "odil/camera/intrinsics.h"
#include "odil/camera/rgbd_frame.h"

namespace odil::app {

/// Parses "fx,fy,cx,cy" (pixels) into K with the given image size and validates it (positive
/// focal lengths, principal point inside the image). Throws std::invalid_argument naming
/// `argument` (e.g. "--intrinsics") and saying what was expected.
camera::Intrinsics ParseIntrinsics(const std::string& text, int width, int height,
                                   const std::string& argument);

/// Reads an 8-bit RGB PNG and a 16-bit depth PNG (depth_m = value * depth_scale_m_per_unit,
/// 0 = invalid) into a frame with intrinsics K. Throws std::runtime_error naming the argument
/// and file for a missing or unreadable file, a depth image that is not 16-bit single-channel,
/// or an RGB and depth of different sizes; std::invalid_argument if K's size differs from the
/// images' (a caller's bug in practice: ParseIntrinsics with the image size avoids it).
camera::RgbdFrame LoadRgbdFrame(const std::string& rgb_path, const std::string& rgb_argument,
                                const std::string& depth_path, const std::string& depth_argument,
                                const camera::Intrinsics& K, double depth_scale_m_per_unit);

/// The size of an image file without decoding all of it is not available in OpenCV; this reads
/// the RGB file and returns its size (for ParseIntrinsics). Throws like LoadRgbdFrame.
cv::Size ReadImageSize(const std::string& path, const std::string& argument);

/// Reads a CV_8UC1 mask PNG (nonzero = object) of the given size. Throws std::runtime_error
/// naming the argument and file if it is missing, not 8-bit single-channel, of another size or
/// all zero.
cv::Mat LoadMask(const std::string& path, const std::string& argument, cv::Size size);

}  // namespace odil::app
