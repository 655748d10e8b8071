#include "odil/camera/image_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <stdexcept>
#include <string>

namespace odil::camera {
namespace {

namespace fs = std::filesystem;

class ImageIo : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::path(::testing::TempDir()) /
           ("odil_camera_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
};

// Expects `call` to throw std::runtime_error whose message contains every one of `parts`.
template <typename F>
void ExpectError(F call, std::initializer_list<std::string> parts) {
  try {
    call();
    ADD_FAILURE() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    for (const std::string& part : parts) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "message '" << e.what() << "' lacks '" << part << "'";
    }
  }
}

TEST_F(ImageIo, RgbRoundTripIsExact) {
  cv::Mat rgb(37, 53, CV_8UC3);
  cv::randu(rgb, 0, 256);
  WriteRgbPng(Path("rgb.png"), rgb);
  const cv::Mat back = ReadRgbPng(Path("rgb.png"));
  ASSERT_EQ(back.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(back, rgb, cv::NORM_INF), 0.0);
}

TEST_F(ImageIo, PureRedStaysRed) {
  const cv::Mat red(8, 8, CV_8UC3, cv::Scalar(255, 0, 0));  // R, G, B
  WriteRgbPng(Path("red.png"), red);
  EXPECT_EQ(ReadRgbPng(Path("red.png")).at<cv::Vec3b>(3, 3), cv::Vec3b(255, 0, 0));
  // The file itself is an ordinary PNG: a BGR reader (OpenCV's default) sees red as (0, 0, 255).
  EXPECT_EQ(cv::imread(Path("red.png")).at<cv::Vec3b>(3, 3), cv::Vec3b(0, 0, 255));
}

TEST_F(ImageIo, DepthRoundTripWithinQuantization) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> z(0.07f, 6.0f);
  for (const double units_per_m : {1000.0, 10000.0}) {
    cv::Mat depth(40, 60, CV_32FC1);
    for (int v = 0; v < depth.rows; ++v) {
      for (int u = 0; u < depth.cols; ++u) depth.at<float>(v, u) = (u % 7 == 0) ? 0.0f : z(rng);
    }
    WriteDepthPng(Path("depth.png"), depth, units_per_m);
    const cv::Mat back = ReadDepthPng(Path("depth.png"), units_per_m);
    ASSERT_EQ(back.type(), CV_32FC1);
    // Half a unit from rounding, plus float rounding of the metres (~6 m * 6e-8).
    const double tol = 0.5 / units_per_m + 1e-6;
    for (int v = 0; v < depth.rows; ++v) {
      for (int u = 0; u < depth.cols; ++u) {
        const float expected = depth.at<float>(v, u);
        if (expected == 0.0f) {
          ASSERT_EQ(back.at<float>(v, u), 0.0f);
        } else {
          ASSERT_NEAR(back.at<float>(v, u), expected, tol) << "units_per_m " << units_per_m;
        }
      }
    }
    // Stored as 16-bit units.
    const cv::Mat raw = cv::imread(Path("depth.png"), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(raw.type(), CV_16UC1);
    EXPECT_EQ(raw.at<uint16_t>(0, 1),
              static_cast<uint16_t>(std::lround(depth.at<float>(0, 1) * units_per_m)));
  }
}

TEST_F(ImageIo, WriteDepthRejectsUnrepresentableValues) {
  const std::string path = Path("bad_depth.png");
  cv::Mat depth(4, 4, CV_32FC1, 1.0f);
  depth.at<float>(2, 3) = 70.0f;  // > 65.535 m at 1 mm units
  ExpectError([&] { WriteDepthPng(path, depth); }, {path, "u=3, v=2", "16-bit"});
  EXPECT_NO_THROW(WriteDepthPng(path, depth, 500.0));  // 2 mm units reach 131 m
  depth.at<float>(2, 3) = std::numeric_limits<float>::quiet_NaN();
  ExpectError([&] { WriteDepthPng(path, depth); }, {path, "finite"});
  depth.at<float>(2, 3) = -0.5f;
  ExpectError([&] { WriteDepthPng(path, depth); }, {path, "non-negative"});
  depth.at<float>(2, 3) = 0.0002f;  // 0.2 mm: would round to the invalid 0
  ExpectError([&] { WriteDepthPng(path, depth); }, {path, "half a unit"});
  ExpectError([&] { WriteDepthPng(path, cv::Mat(4, 4, CV_16UC1)); }, {path, "CV_32FC1"});
  ExpectError([&] { WriteDepthPng(path, depth, 0.0); }, {path, "units_per_m"});
}

TEST_F(ImageIo, ReadDepthRejects8BitAndColour) {
  const std::string mask_path = Path("mask.png"), rgb_path = Path("rgb.png");
  WriteMaskPng(mask_path, cv::Mat(5, 5, CV_8UC1, cv::Scalar(1)));
  WriteRgbPng(rgb_path, cv::Mat(5, 5, CV_8UC3, cv::Scalar(1, 2, 3)));
  ExpectError([&] { ReadDepthPng(mask_path); }, {mask_path, "16-bit", "8-bit unsigned, 1 channel"});
  ExpectError([&] { ReadDepthPng(rgb_path); }, {rgb_path, "16-bit", "3 channels"});
}

TEST_F(ImageIo, ReadRgbAndMaskRejectWrongTypes) {
  const std::string depth_path = Path("depth.png"), rgb_path = Path("rgb.png");
  WriteDepthPng(depth_path, cv::Mat(5, 5, CV_32FC1, 1.0f));
  WriteRgbPng(rgb_path, cv::Mat(5, 5, CV_8UC3, cv::Scalar(1, 2, 3)));
  ExpectError([&] { ReadRgbPng(depth_path); }, {depth_path, "16-bit unsigned"});
  ExpectError([&] { ReadMaskPng(rgb_path); }, {rgb_path, "3 channels"});
  ExpectError([&] { WriteRgbPng(rgb_path, cv::Mat(5, 5, CV_8UC1)); }, {rgb_path, "3-channel"});
  ExpectError([&] { WriteMaskPng(rgb_path, cv::Mat(5, 5, CV_8UC3)); }, {rgb_path, "CV_8UC1"});
  ExpectError([&] { WriteRgbPng(rgb_path, cv::Mat()); }, {rgb_path, "empty"});
}

TEST_F(ImageIo, MissingOrUndecodableFilesNameThePath) {
  const std::string missing = Path("no_such_file.png");
  ExpectError([&] { ReadRgbPng(missing); }, {"ReadRgbPng", missing, "does not exist"});
  ExpectError([&] { ReadDepthPng(missing); }, {"ReadDepthPng", missing, "does not exist"});
  ExpectError([&] { ReadMaskPng(missing); }, {"ReadMaskPng", missing, "does not exist"});
  const std::string garbage = Path("garbage.png");
  {
    std::FILE* f = std::fopen(garbage.c_str(), "w");
    std::fputs("not a png", f);
    std::fclose(f);
  }
  ExpectError([&] { ReadRgbPng(garbage); }, {garbage, "not a PNG file"});
  ExpectError([&] { ReadRgbPng(dir_.string()); }, {dir_.string(), "not a regular file"});
}

// Writes `bytes` to `path` as they are.
void WriteBytes(const std::string& path, const std::string& bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr) << path;
  std::fwrite(bytes.data(), 1, bytes.size(), f);
  std::fclose(f);
}

// A PNG signature and an IHDR chunk declaring width x height (8-bit RGB), and nothing else.
std::string PngHeader(std::uint32_t width, std::uint32_t height) {
  std::string bytes = "\x89PNG\r\n\x1a\n";
  auto put32 = [&](std::uint32_t v) {
    for (int shift = 24; shift >= 0; shift -= 8)
      bytes.push_back(static_cast<char>((v >> shift) & 0xff));
  };
  put32(13);
  bytes += "IHDR";
  put32(width);
  put32(height);
  bytes += std::string("\x08\x02\x00\x00\x00", 5);
  put32(0);  // CRC (wrong; the size check comes first)
  return bytes;
}

TEST_F(ImageIo, OtherFormatsAreRefusedEvenIfOpenCvDecodesThem) {
  const cv::Mat rgb(4, 6, CV_8UC3, cv::Scalar(10, 20, 30));
  const std::string jpeg = Path("photo.jpg"), named_png = Path("photo.png");
  ASSERT_TRUE(cv::imwrite(jpeg, rgb));
  ASSERT_FALSE(cv::imread(jpeg).empty());  // OpenCV would have decoded it.
  fs::copy_file(jpeg, named_png);
  ExpectError([&] { ReadRgbPng(named_png); }, {"ReadRgbPng", named_png, "not a PNG file"});
  ExpectError([&] { ReadPngSize(named_png); }, {"ReadPngSize", named_png, "not a PNG file"});
}

TEST_F(ImageIo, AHugeDeclaredSizeIsRefusedBeforeDecoding) {
  const std::string huge = Path("huge.png");
  WriteBytes(huge, PngHeader(100000, 100000));
  ExpectError([&] { ReadRgbPng(huge); }, {huge, "declares 100000x100000 pixels", "16384 per side"});
  ExpectError([&] { ReadMaskPng(huge); }, {huge, "declares 100000x100000"});
  // Within each side's limit but over the total: 16384 x 8192 = 2^27 pixels.
  WriteBytes(huge, PngHeader(16384, 8192));
  ExpectError([&] { ReadDepthPng(huge); }, {huge, "declares 16384x8192", "67108864 in all"});
  WriteBytes(huge, PngHeader(0, 5));
  ExpectError([&] { ReadPngSize(huge); }, {huge, "declares 0x5"});
  // A header alone at an allowed size is read as such, and then fails to decode.
  WriteBytes(huge, PngHeader(640, 480));
  EXPECT_EQ(ReadPngSize(huge), cv::Size(640, 480));
  ExpectError([&] { ReadRgbPng(huge); }, {huge, "decoded"});
  WriteBytes(huge, PngHeader(640, 480).substr(0, 20));
  ExpectError([&] { ReadPngSize(huge); }, {huge, "no PNG header chunk"});
}

TEST_F(ImageIo, PngSizeIsReadFromTheHeader) {
  WriteRgbPng(Path("rgb.png"), cv::Mat(7, 9, CV_8UC3, cv::Scalar(1, 2, 3)));
  EXPECT_EQ(ReadPngSize(Path("rgb.png")), cv::Size(9, 7));
  WriteDepthPng(Path("depth.png"), cv::Mat(3, 2, CV_32FC1, 1.0f));
  EXPECT_EQ(ReadPngSize(Path("depth.png")), cv::Size(2, 3));
}

TEST_F(ImageIo, UnwritablePathsNameThePath) {
  const cv::Mat rgb(4, 4, CV_8UC3, cv::Scalar(0, 0, 0));
  const std::string no_dir = Path("missing_dir/rgb.png");
  ExpectError([&] { WriteRgbPng(no_dir, rgb); }, {no_dir, "does not exist"});
  const std::string jpeg = Path("rgb.jpg");
  ExpectError([&] { WriteRgbPng(jpeg, rgb); }, {jpeg, ".png"});
  EXPECT_NO_THROW(WriteRgbPng(Path("upper.PNG"), rgb));
}

TEST_F(ImageIo, MaskRoundTripKeepsNonzeroPattern) {
  cv::Mat mask = cv::Mat::zeros(6, 6, CV_8UC1);
  mask.at<uint8_t>(1, 1) = 1;
  mask.at<uint8_t>(2, 4) = 7;
  mask.at<uint8_t>(5, 0) = 255;
  WriteMaskPng(Path("mask.png"), mask);
  const cv::Mat back = ReadMaskPng(Path("mask.png"));
  ASSERT_EQ(back.type(), CV_8UC1);
  for (int v = 0; v < 6; ++v) {
    for (int u = 0; u < 6; ++u) {
      EXPECT_EQ(back.at<uint8_t>(v, u), mask.at<uint8_t>(v, u) != 0 ? 255 : 0);
    }
  }
}

}  // namespace
}  // namespace odil::camera
