// libFuzzer target for the PNG readers of demos, recordings and `odil pose`:
// camera::ReadPngSize, ReadRgbPng, ReadDepthPng and ReadMaskPng (src/camera/image_io.cc). Run it
// with scripts/fuzz.sh; findings and what a user gets for each bad input are in
// docs/bad-inputs.md.
//
// The input is the bytes of one file, written to image.png in a per-process temporary folder
// (mkdtemp under $TMPDIR, removed at exit), and given to all four readers.
//
// The property checked: each reader either returns or throws exactly std::runtime_error (the
// type image_io.h documents; not a subclass such as std::filesystem::filesystem_error, not
// cv::Exception, not std::bad_alloc). Any other exception, a crash, a sanitizer report, a leak,
// a hang or more than the memory limit is a finding. What loads must also be what the header
// declares and what the reader promises (pixel type, size), and must survive the matching writer:
// RGB and depth exactly, a mask as its nonzero pattern.

#include <cstdint>
#include <exception>
#include <filesystem>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <typeinfo>

#include "fuzz_support.h"
#include "odil/camera/image_io.h"

namespace {

namespace fs = std::filesystem;
using odil::fuzz::Verbose;

constexpr char kTarget[] = "fuzz_image_readers";

[[noreturn]] void Finding(const std::string& what) { odil::fuzz::Finding(kTarget, what); }

// Runs `read`; returns the image, or an empty Mat if it threw std::runtime_error itself.
template <typename Read>
cv::Mat Attempt(const char* name, Read read) {
  try {
    return read();
  } catch (const std::exception& e) {
    if (typeid(e) != typeid(std::runtime_error)) {
      Finding(std::string(name) + " threw " + typeid(e).name() +
              " instead of std::runtime_error: " + e.what());
    }
    if (Verbose()) std::fprintf(stderr, "fuzz_image_readers: %s refused: %s\n", name, e.what());
  }
  return cv::Mat();
}

bool Equal(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0.0;
}

void CheckLoaded(const char* name, const cv::Mat& image, int type, const cv::Size& declared) {
  if (image.type() != type) Finding(std::string(name) + " returned the wrong pixel type");
  if (image.size() != declared) {
    Finding(std::string(name) + " returned " + std::to_string(image.cols) + "x" +
            std::to_string(image.rows) + ", the header declares " + std::to_string(declared.width) +
            "x" + std::to_string(declared.height));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const fs::path& dir = odil::fuzz::TempFolder(kTarget);
  const fs::path path = dir / "image.png", copy = dir / "copy.png";
  odil::fuzz::WriteBytes(kTarget, path, std::string(reinterpret_cast<const char*>(data), size));
  cv::Size declared;
  bool has_size = false;
  try {
    declared = odil::camera::ReadPngSize(path);
    has_size = true;
  } catch (const std::exception& e) {
    if (typeid(e) != typeid(std::runtime_error)) {
      Finding(std::string("ReadPngSize threw ") + typeid(e).name() + ": " + e.what());
    }
  }

  const cv::Mat rgb = Attempt("ReadRgbPng", [&] { return odil::camera::ReadRgbPng(path); });
  const cv::Mat depth_m =
      Attempt("ReadDepthPng", [&] { return odil::camera::ReadDepthPng(path, 1000.0); });
  const cv::Mat mask = Attempt("ReadMaskPng", [&] { return odil::camera::ReadMaskPng(path); });
  if ((!rgb.empty() || !depth_m.empty() || !mask.empty()) && !has_size) {
    Finding("a reader decoded a file whose header ReadPngSize refused");
  }
  if (!rgb.empty()) {
    CheckLoaded("ReadRgbPng", rgb, CV_8UC3, declared);
    odil::camera::WriteRgbPng(copy, rgb);
    if (!Equal(odil::camera::ReadRgbPng(copy), rgb)) Finding("RGB changed through write + read");
  }
  if (!depth_m.empty()) {
    CheckLoaded("ReadDepthPng", depth_m, CV_32FC1, declared);
    odil::camera::WriteDepthPng(copy, depth_m, 1000.0);
    if (!Equal(odil::camera::ReadDepthPng(copy, 1000.0), depth_m)) {
      Finding("depth changed through write + read");
    }
  }
  if (!mask.empty()) {
    CheckLoaded("ReadMaskPng", mask, CV_8UC1, declared);
    odil::camera::WriteMaskPng(copy, mask);
    cv::Mat nonzero;
    cv::compare(mask, 0, nonzero, cv::CMP_NE);
    if (!Equal(odil::camera::ReadMaskPng(copy), nonzero))
      Finding("mask changed through write + read");
  }
  if (Verbose()) {
    std::fprintf(stderr, "fuzz_image_readers: rgb %s, depth %s, mask %s\n",
                 rgb.empty() ? "refused" : "loaded", depth_m.empty() ? "refused" : "loaded",
                 mask.empty() ? "refused" : "loaded");
  }
  return 0;
}
