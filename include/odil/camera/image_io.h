#pragma once
// PNG files for RGB, depth and mask images (demonstration recordings, bottleneck images). PNG
// because it is lossless: a JPEG'd depth image or mask would be silently corrupted.
//
// Every function throws std::runtime_error whose message names the function, the path and what
// is wrong (missing file, a file that is not a PNG, undecodable file, a declared size beyond the
// limit below, wrong pixel type, out-of-range depth, unwritable path). Writers require a ".png"
// extension (any case), since OpenCV picks the encoder from it.

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

namespace odil::camera {

/// The largest image the readers decode: 16384 pixels per side and 2^26 (67 million) pixels in
/// all, e.g. 8192 x 8192; far above any RGB-D camera (a 4K colour image has 8.3 million), and
/// the decoded 8-bit RGB is at most 200 MB. A larger declared size is refused from the file's
/// header, before any memory is allocated for the pixels.
constexpr std::uint32_t kMaxPngSide = 16384;
constexpr std::uint64_t kMaxPngPixels = std::uint64_t{1} << 26;

/// The width and height a PNG file declares in its header, without decoding the pixels. Throws
/// as the readers do for a missing file, a file that is not a PNG (any other format, even one
/// OpenCV could decode) and a size beyond kMaxPngSide / kMaxPngPixels.
cv::Size ReadPngSize(const std::string& path);

/// Writes a CV_8UC3 image held in RGB order (odil's convention) as an 8-bit colour PNG. OpenCV's
/// encoder expects BGR, so the channels are swapped on the way out: the file is a normal RGB PNG.
void WriteRgbPng(const std::string& path, const cv::Mat& rgb);

/// Reads an 8-bit 3-channel PNG and returns it as CV_8UC3 in RGB order. Grey, 16-bit or
/// alpha PNGs are rejected (they are not what WriteRgbPng produces).
cv::Mat ReadRgbPng(const std::string& path);

/// Writes a CV_32FC1 depth image in metres as a 16-bit single-channel PNG holding
/// round(depth_m * units_per_m), 0 = invalid. The default 1000 units per metre (1 mm) is the
/// RealSense Z16 convention for the D415 and reaches 65.535 m; use 10000 (0.1 mm, the D405's
/// depth unit) for close-range data up to 6.5535 m. Rejects, naming the first offending pixel:
/// NaN, infinite or negative depth, depth beyond 65535 units, and positive depth below half a
/// unit (it would be written as 0 and read back as invalid). units_per_m is not stored in the
/// file: readers must use the same value.
void WriteDepthPng(const std::string& path, const cv::Mat& depth_m, double units_per_m = 1000.0);

/// Reads a 16-bit single-channel PNG written with `units_per_m` units per metre and returns
/// CV_32FC1 metres (0 stays 0 = invalid). An 8-bit or multi-channel file is rejected.
cv::Mat ReadDepthPng(const std::string& path, double units_per_m = 1000.0);

/// Writes a CV_8UC1 mask as an 8-bit grey PNG with every nonzero pixel stored as 255, so the
/// file is viewable and ReadMaskPng(WriteMaskPng(m)) is nonzero exactly where m is.
void WriteMaskPng(const std::string& path, const cv::Mat& mask);

/// Reads an 8-bit single-channel PNG as a CV_8UC1 mask (values as stored; nonzero = object).
cv::Mat ReadMaskPng(const std::string& path);

}  // namespace odil::camera
