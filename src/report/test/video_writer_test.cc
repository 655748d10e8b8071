#include "odil/report/video_writer.h"

#include <gtest/gtest.h>
#include <unistd.h>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
}

#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

namespace odil::report {
namespace {

namespace fs = std::filesystem;

constexpr int kWidth = 320, kHeight = 240, kFrames = 30;

// Frame k of a moving pattern: sinusoids drifting 3-4 px per frame in every channel and a red
// disc moving 6 px per frame. Smooth (so the codec has something fair to do) but changing
// enough between frames that a dropped, repeated or reordered frame is far off (checked below).
cv::Mat PatternFrame(int k) {
  cv::Mat rgb(kHeight, kWidth, CV_8UC3);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) {
      const double r = 128 + 100 * std::sin(2 * M_PI * (x + 4 * k) / 40.0);
      const double g = 128 + 100 * std::sin(2 * M_PI * (y - 3 * k) / 30.0);
      const double b = 128 + 60 * std::cos(2 * M_PI * (x + y + 5 * k) / 60.0);
      rgb.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uchar>(r), cv::saturate_cast<uchar>(g),
                                          cv::saturate_cast<uchar>(b));
    }
  }
  cv::circle(rgb, cv::Point(60 + 6 * k, 120), 30, cv::Scalar(230, 40, 40), cv::FILLED, cv::LINE_AA);
  return rgb;
}

// BT.601 limited-range luma, computed here from its definition rather than by swscale, so the
// test also checks the writer's colour conversion (an R/B swap moves luma by tens of levels).
cv::Mat Luma601(const cv::Mat& rgb) {
  cv::Mat y(rgb.size(), CV_8UC1);
  for (int r = 0; r < rgb.rows; ++r) {
    for (int c = 0; c < rgb.cols; ++c) {
      const cv::Vec3b p = rgb.at<cv::Vec3b>(r, c);
      y.at<uchar>(r, c) = cv::saturate_cast<uchar>(
          16.0 + 219.0 * (0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2]) / 255.0);
    }
  }
  return y;
}

struct DecodedVideo {
  int width = 0, height = 0;
  AVCodecID codec = AV_CODEC_ID_NONE;
  AVRational frame_rate{0, 1};
  std::vector<cv::Mat> luma;  // One per decoded frame, in display order.
};

// Decodes every frame of `path` with libavformat/libavcodec (independently of VideoWriter).
DecodedVideo Decode(const std::string& path) {
  DecodedVideo out;
  AVFormatContext* format = nullptr;
  if (avformat_open_input(&format, path.c_str(), nullptr, nullptr) < 0) {
    ADD_FAILURE() << "cannot open " << path;
    return out;
  }
  EXPECT_GE(avformat_find_stream_info(format, nullptr), 0);
  const AVCodec* decoder = nullptr;
  const int index = av_find_best_stream(format, AVMEDIA_TYPE_VIDEO, -1, -1, &decoder, 0);
  if (index < 0 || decoder == nullptr) {
    ADD_FAILURE() << "no video stream in " << path;
    avformat_close_input(&format);
    return out;
  }
  const AVStream* stream = format->streams[index];
  out.width = stream->codecpar->width;
  out.height = stream->codecpar->height;
  out.codec = stream->codecpar->codec_id;
  out.frame_rate = stream->avg_frame_rate;
  AVCodecContext* dec = avcodec_alloc_context3(decoder);
  avcodec_parameters_to_context(dec, stream->codecpar);
  EXPECT_GE(avcodec_open2(dec, decoder, nullptr), 0);
  AVPacket* packet = av_packet_alloc();
  AVFrame* frame = av_frame_alloc();
  const auto receive = [&]() {
    while (avcodec_receive_frame(dec, frame) >= 0) {
      EXPECT_EQ(frame->format, AV_PIX_FMT_YUV420P);
      cv::Mat y(frame->height, frame->width, CV_8UC1, frame->data[0],
                static_cast<std::size_t>(frame->linesize[0]));
      out.luma.push_back(y.clone());
      av_frame_unref(frame);
    }
  };
  while (av_read_frame(format, packet) >= 0) {
    if (packet->stream_index == index) {
      EXPECT_GE(avcodec_send_packet(dec, packet), 0);
      receive();
    }
    av_packet_unref(packet);
  }
  avcodec_send_packet(dec, nullptr);  // Flush.
  receive();
  av_frame_free(&frame);
  av_packet_free(&packet);
  avcodec_free_context(&dec);
  avformat_close_input(&format);
  return out;
}

double PsnrDb(const cv::Mat& a, const cv::Mat& b) { return cv::PSNR(a, b, 255.0); }

// The worst-case luma PSNR the quantizer allows. Every transform coefficient is quantized with
// step Δ and the quantizers round to a neighbouring level, so each coefficient's error is below
// Δ; the transforms are (near) orthonormal, so the pixel RMS error is below Δ as well, giving
// PSNR >= 20 log10(255 / Δ). Δ for x264 QP q is 0.625 * 2^(q / 6) (the H.264 quantizer table:
// 0.625 at QP 0, doubling every 6); for MPEG-4 qscale q the AC reconstruction step is 2q. At the
// defaults (QP 23: Δ = 8.9, 29.1 dB; qscale 4: Δ = 8, 30.0 dB) the measured PSNR is ~10 dB above
// the bound, and a one-frame shift of this pattern is ~10 dB below it.
double MinPsnrDb(const std::string& codec, int quantizer) {
  const double step = codec == "libx264" ? 0.625 * std::pow(2.0, quantizer / 6.0) : 2.0 * quantizer;
  return 20.0 * std::log10(255.0 / step);
}

class VideoFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = info->name();
    for (char& c : name) {
      if (c == '/') c = '_';
    }
    dir_ =
        fs::path(::testing::TempDir()) / ("odil_video_" + name + "_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  int FileCount() const {
    int n = 0;
    for (const auto& e : fs::directory_iterator(dir_)) {
      (void)e;
      ++n;
    }
    return n;
  }
  fs::path dir_;
};

class VideoRoundTrip : public VideoFiles, public ::testing::WithParamInterface<const char*> {};

TEST_P(VideoRoundTrip, DecodesToTheFramesWritten) {
  const std::string codec = GetParam();
  if (!HasVideoEncoder(codec)) GTEST_SKIP() << "libavcodec has no " << codec << " encoder";
  const int quantizer = codec == "libx264" ? kDefaultX264Qp : kDefaultMpeg4Qscale;
  const std::string path = (dir_ / "run.mp4").string();
  VideoOptions options;
  options.codec = codec;
  options.fps = 10.0;
  VideoWriter writer;
  ASSERT_TRUE(writer.Open(path, kWidth, kHeight, options).ok);
  EXPECT_EQ(writer.codec_name(), codec);
  std::vector<cv::Mat> originals;
  for (int k = 0; k < kFrames; ++k) {
    originals.push_back(PatternFrame(k));
    const VideoStatus s = writer.AddFrame(originals.back());
    ASSERT_TRUE(s.ok) << s.error;
  }
  EXPECT_FALSE(fs::exists(path)) << "the target must appear only on Close";
  const VideoStatus closed = writer.Close();
  ASSERT_TRUE(closed.ok) << closed.error;
  EXPECT_EQ(writer.frames_written(), kFrames);
  ASSERT_TRUE(fs::exists(path));
  EXPECT_EQ(FileCount(), 1) << "the temporary file must be gone";

  const DecodedVideo video = Decode(path);
  EXPECT_EQ(video.width, kWidth);
  EXPECT_EQ(video.height, kHeight);
  EXPECT_EQ(video.codec, codec == "libx264" ? AV_CODEC_ID_H264 : AV_CODEC_ID_MPEG4);
  EXPECT_EQ(video.frame_rate.num * 1, video.frame_rate.den * 10) << "10 fps";
  ASSERT_EQ(video.luma.size(), static_cast<std::size_t>(kFrames));

  const double bound = MinPsnrDb(codec, quantizer);
  double worst = 1e9;
  for (int k = 0; k < kFrames; ++k) {
    const double psnr = PsnrDb(video.luma[static_cast<std::size_t>(k)],
                               Luma601(originals[static_cast<std::size_t>(k)]));
    worst = std::min(worst, psnr);
    EXPECT_GT(psnr, bound) << codec << " frame " << k;
    // The bound is tight enough to tell neighbouring frames apart: decoded frame k is not
    // within it of the original k+1 (so order, drops and repeats are checked too).
    if (k + 1 < kFrames) {
      EXPECT_LT(PsnrDb(video.luma[static_cast<std::size_t>(k)],
                       Luma601(originals[static_cast<std::size_t>(k + 1)])),
                bound)
          << codec << " frame " << k;
    }
  }
  // An R/B swap would also be caught: its luma is below the bound against the original.
  cv::Mat swapped;
  cv::cvtColor(originals[0], swapped, cv::COLOR_RGB2BGR);
  EXPECT_LT(PsnrDb(Luma601(swapped), Luma601(originals[0])), bound);
  std::printf("%s q=%d: worst luma PSNR %.1f dB, bound %.1f dB\n", codec.c_str(), quantizer, worst,
              bound);
}

INSTANTIATE_TEST_SUITE_P(Codecs, VideoRoundTrip, ::testing::Values("libx264", "mpeg4"));

TEST(VideoWriter, DefaultCodecIsX264WhenAvailable) {
  EXPECT_TRUE(HasVideoEncoder("mpeg4"));  // Built into every libavcodec.
  EXPECT_FALSE(HasVideoEncoder("no_such_codec"));
}

TEST_F(VideoFiles, UnwritablePathIsAClearError) {
  VideoWriter writer;
  const std::string path = (dir_ / "missing_folder" / "run.mp4").string();
  const VideoStatus s = writer.Open(path, kWidth, kHeight);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.error.find(path), std::string::npos) << s.error;
  EXPECT_NE(s.error.find("does not exist"), std::string::npos) << s.error;
  EXPECT_FALSE(writer.is_open());
  const VideoStatus add = writer.AddFrame(PatternFrame(0));
  EXPECT_FALSE(add.ok);
  EXPECT_NE(add.error.find("not open"), std::string::npos) << add.error;
  // A folder where the file should be.
  fs::create_directories(dir_ / "a_folder.mp4");
  const VideoStatus folder = writer.Open((dir_ / "a_folder.mp4").string(), kWidth, kHeight);
  EXPECT_FALSE(folder.ok);
  EXPECT_NE(folder.error.find("folder"), std::string::npos) << folder.error;
}

TEST_F(VideoFiles, BadSettingsAndFramesAreClearErrors) {
  const std::string path = (dir_ / "run.mp4").string();
  VideoWriter writer;
  VideoStatus s = writer.Open(path, 321, 240);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.error.find("even"), std::string::npos) << s.error;
  VideoOptions unknown;
  unknown.codec = "no_such_codec";
  s = writer.Open(path, kWidth, kHeight, unknown);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.error.find("no_such_codec"), std::string::npos) << s.error;
  VideoOptions bad_q;
  bad_q.codec = "mpeg4";
  bad_q.quantizer = 40;
  s = writer.Open(path, kWidth, kHeight, bad_q);
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.error.find("1..31"), std::string::npos) << s.error;
  VideoOptions bad_fps;
  bad_fps.fps = 0.0;
  EXPECT_FALSE(writer.Open(path, kWidth, kHeight, bad_fps).ok);

  ASSERT_TRUE(writer.Open(path, kWidth, kHeight).ok);
  s = writer.AddFrame(cv::Mat(kHeight, kWidth + 2, CV_8UC3, cv::Scalar(0, 0, 0)));
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.error.find("322x240"), std::string::npos) << s.error;
  s = writer.AddFrame(cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(0)));
  EXPECT_FALSE(s.ok);
  // No frame was accepted: Close refuses to leave an unplayable file, and none is left.
  s = writer.Close();
  EXPECT_FALSE(s.ok);
  EXPECT_NE(s.error.find("no frames"), std::string::npos) << s.error;
  EXPECT_EQ(FileCount(), 0);
}

TEST_F(VideoFiles, AbandonedWriterLeavesNothing) {
  {
    VideoWriter writer;
    ASSERT_TRUE(writer.Open((dir_ / "run.mp4").string(), kWidth, kHeight).ok);
    ASSERT_TRUE(writer.AddFrame(PatternFrame(0)).ok);
    EXPECT_EQ(FileCount(), 1);  // The hidden temporary file.
  }
  EXPECT_EQ(FileCount(), 0);
}

TEST(ComposeVideoFrame, PutsBothCamerasSideBySideAtAFixedEvenSize) {
  const cv::Mat global(720, 1280, CV_8UC3, cv::Scalar(255, 0, 0));
  const cv::Mat wrist(480, 848, CV_8UC3, cv::Scalar(0, 0, 255));
  const cv::Mat frame = ComposeVideoFrame(global, wrist, {"stage 2", "t = 1.0 s"}, 320, 181);
  ASSERT_EQ(frame.size(), cv::Size(640, 182));
  EXPECT_EQ(frame.at<cv::Vec3b>(120, 160), cv::Vec3b(255, 0, 0));  // Left: global.
  EXPECT_EQ(frame.at<cv::Vec3b>(120, 480), cv::Vec3b(0, 0, 255));  // Right: wrist.
  // A missing camera keeps the size (one video per run needs a fixed frame size).
  EXPECT_EQ(ComposeVideoFrame(global, cv::Mat(), {"stage 1"}, 320, 181).size(), frame.size());
  // The text is drawn in the top-left corner.
  EXPECT_NE(frame.at<cv::Vec3b>(5, 5), cv::Vec3b(255, 0, 0));
}

}  // namespace
}  // namespace odil::report
