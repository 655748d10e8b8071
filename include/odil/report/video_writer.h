#pragma once
// VideoWriter: MP4 files of a run (both cameras, the stage shown) through Debian's FFmpeg
// libraries (libavformat / libavcodec / libswscale). H.264 via the "libx264" encoder when
// libavcodec has it, else MPEG-4 part 2 ("mpeg4", built into libavcodec); pixel format yuv420p
// (what browsers and players decode), so width and height must be even. The file is written
// under a temporary name beside the target and renamed on Close(): an interrupted run never
// leaves a truncated .mp4 that looks complete. docs/report.md.
//
//   VideoWriter video;
//   if (auto s = video.Open("out/run/run.mp4", 1280, 360); !s) log(s.error);
//   for (...) (void)video.AddFrame(ComposeVideoFrame(global, wrist, {"stage 2", "t = 3.1 s"}));
//   if (auto s = video.Close(); !s) log(s.error);
//
// Failures (unwritable path, no encoder, wrong frame size) are expected at run time and do not
// stop a servo run, so they are returned as a [[nodiscard]] VideoStatus naming the problem.

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace odil::report {

struct [[nodiscard]] VideoStatus {
  bool ok = true;
  std::string error;  ///< "VideoWriter::Open('x.mp4'): ..." when !ok.
  explicit operator bool() const { return ok; }
};

struct VideoOptions {
  /// Frames per second: the servo's control rate (10 Hz), so one frame is one step.
  double fps = 10.0;
  /// Encoder name; empty = "libx264" if available, else "mpeg4".
  std::string codec;
  /// Constant quantizer, lower = better and bigger: x264's QP (0..51) or MPEG-4's qscale
  /// (1..31); -1 = the default for the codec (kDefaultX264Qp / kDefaultMpeg4Qscale). A constant
  /// quantizer (rather than a bitrate) bounds every frame's error, so quality does not dip when
  /// the scene moves, and it is what the round-trip test derives its PSNR bound from.
  int quantizer = -1;
};

/// x264 QP 23 (the number x264 also uses as its default CRF) and MPEG-4 qscale 4 both give a
/// quantizer step of about 8-9 grey levels: clearly legible frames at ~1 MB per minute.
constexpr int kDefaultX264Qp = 23;
constexpr int kDefaultMpeg4Qscale = 4;

/// True if libavcodec has an encoder of this name ("libx264", "mpeg4").
bool HasVideoEncoder(const std::string& name);

class VideoWriter {
 public:
  VideoWriter();
  /// Discards an unfinished file (no Close): the temporary file is deleted.
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;

  /// Starts `path` (a .mp4 name) with frames of width x height (even, at least 16 x 16).
  VideoStatus Open(const std::string& path, int width, int height,
                   const VideoOptions& options = {});
  /// Appends one CV_8UC3 RGB frame of the size given to Open.
  VideoStatus AddFrame(const cv::Mat& rgb);
  /// Flushes the encoder, finishes the MP4 and renames it to the path given to Open. A file
  /// with no frames is an error (it would not play).
  VideoStatus Close();

  bool is_open() const;
  /// The encoder in use ("libx264" or "mpeg4"), empty before Open.
  const std::string& codec_name() const;
  int frames_written() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One video frame of a run: the global and wrist images side by side, each letterboxed into
/// panel_width x panel_height (so the frame size is fixed even if a camera is missing for a
/// step; an empty Mat shows "no frame"), with `lines` (stage, time...) drawn at the top left.
/// The result is (2 * panel_width) x panel_height rounded up to even numbers.
cv::Mat ComposeVideoFrame(const cv::Mat& global_rgb, const cv::Mat& wrist_rgb,
                          const std::vector<std::string>& lines, int panel_width = 640,
                          int panel_height = 360);

}  // namespace odil::report
