#include "odil/report/video_writer.h"

#include <unistd.h>

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/dict.h>
#include <libavutil/imgutils.h>
#include <libavutil/log.h>
#include <libavutil/opt.h>
#include <libswscale/swscale.h>
}

#include <cmath>
#include <filesystem>
#include <mutex>
#include <system_error>

#include "odil/report/draw.h"

namespace odil::report {
namespace {

namespace fs = std::filesystem;

std::string AvError(int code) {
  char buffer[AV_ERROR_MAX_STRING_SIZE] = {0};
  av_strerror(code, buffer, sizeof(buffer));
  return buffer;
}

// libavcodec and libx264 print encoder settings and statistics at "info" level on stderr, which
// would interleave with odil's own progress output on every run; real errors still show.
void QuietFfmpegLogs() {
  static std::once_flag once;
  std::call_once(once, [] { av_log_set_level(AV_LOG_ERROR); });
}

}  // namespace

bool HasVideoEncoder(const std::string& name) {
  return avcodec_find_encoder_by_name(name.c_str()) != nullptr;
}

struct VideoWriter::Impl {
  std::string path;
  fs::path tmp_path;
  std::string codec;
  int width = 0;
  int height = 0;
  std::int64_t next_pts = 0;
  int frames = 0;
  bool failed = false;  // A write failed: the file is unusable, Close discards it.
  AVFormatContext* format = nullptr;
  AVCodecContext* encoder = nullptr;
  AVStream* stream = nullptr;
  AVFrame* frame = nullptr;
  AVPacket* packet = nullptr;
  SwsContext* sws = nullptr;

  VideoStatus Error(const char* function, const std::string& what) {
    return VideoStatus{false,
                       std::string("VideoWriter::") + function + "('" + path + "'): " + what};
  }

  // Frees everything; the temporary file is removed unless it has been renamed already.
  void Release() {
    sws_freeContext(sws);
    sws = nullptr;
    av_frame_free(&frame);
    av_packet_free(&packet);
    avcodec_free_context(&encoder);
    if (format != nullptr) {
      if (format->pb != nullptr) avio_closep(&format->pb);
      avformat_free_context(format);
      format = nullptr;
    }
    stream = nullptr;
    if (!tmp_path.empty()) {
      std::error_code ec;
      fs::remove(tmp_path, ec);
      tmp_path.clear();
    }
  }

  // Moves every packet the encoder has ready into the file.
  int Drain() {
    while (true) {
      int rc = avcodec_receive_packet(encoder, packet);
      if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) return 0;
      if (rc < 0) return rc;
      av_packet_rescale_ts(packet, encoder->time_base, stream->time_base);
      packet->stream_index = stream->index;
      rc = av_interleaved_write_frame(format, packet);  // Takes ownership of the payload.
      if (rc < 0) return rc;
    }
  }
};

VideoWriter::VideoWriter() : impl_(std::make_unique<Impl>()) {}

VideoWriter::~VideoWriter() { impl_->Release(); }

bool VideoWriter::is_open() const { return impl_->encoder != nullptr; }
const std::string& VideoWriter::codec_name() const { return impl_->codec; }
int VideoWriter::frames_written() const { return impl_->frames; }

VideoStatus VideoWriter::Open(const std::string& path, int width, int height,
                              const VideoOptions& options) {
  Impl& m = *impl_;
  QuietFfmpegLogs();
  if (is_open()) return m.Error("Open", "already open; Close() it first");
  m.Release();
  m = Impl{};
  m.path = path;
  if (width < 16 || height < 16 || width % 2 != 0 || height % 2 != 0) {
    return m.Error("Open",
                   "frame size " + std::to_string(width) + "x" + std::to_string(height) +
                       " must be even and at least 16x16 (yuv420p halves the colour "
                       "resolution in both directions; ComposeVideoFrame gives even sizes)");
  }
  if (!std::isfinite(options.fps) || options.fps <= 0.0 || options.fps > 240.0) {
    return m.Error("Open", "fps must be in (0, 240], got " + std::to_string(options.fps));
  }
  const fs::path target(path);
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(parent, ec)) {
    return m.Error("Open", "folder '" + parent.string() + "' does not exist");
  }
  if (::access(parent.c_str(), W_OK) != 0) {
    return m.Error("Open", "folder '" + parent.string() + "' is not writable");
  }
  if (fs::is_directory(target, ec)) return m.Error("Open", "the path is a folder");

  std::string codec = options.codec;
  if (codec.empty()) codec = HasVideoEncoder("libx264") ? "libx264" : "mpeg4";
  const AVCodec* encoder = avcodec_find_encoder_by_name(codec.c_str());
  if (encoder == nullptr) {
    return m.Error("Open", "libavcodec has no encoder '" + codec + "'");
  }
  if (encoder->type != AVMEDIA_TYPE_VIDEO) {
    return m.Error("Open", "'" + codec + "' is not a video encoder");
  }
  const bool x264 = codec == "libx264";
  const int quantizer =
      options.quantizer >= 0 ? options.quantizer : (x264 ? kDefaultX264Qp : kDefaultMpeg4Qscale);
  if (x264 ? quantizer > 51 : (quantizer < 1 || quantizer > 31)) {
    return m.Error("Open", "quantizer " + std::to_string(quantizer) + " is outside " +
                               (x264 ? "0..51 (x264 QP)" : "1..31 (MPEG-4 qscale)"));
  }
  m.codec = codec;
  m.width = width;
  m.height = height;
  // Same folder as the target, so the final rename is atomic; hidden, so a folder listing
  // during the run does not show a video that is not finished.
  m.tmp_path = parent / ("." + target.filename().string() + ".tmp" + std::to_string(::getpid()));

  // The temporary name does not end in .mp4, so the container is named explicitly.
  int rc = avformat_alloc_output_context2(&m.format, nullptr, "mp4", m.tmp_path.c_str());
  if (rc < 0 || m.format == nullptr) {
    m.tmp_path.clear();
    return m.Error("Open", "libavformat has no mp4 muxer: " + AvError(rc));
  }
  m.stream = avformat_new_stream(m.format, nullptr);
  m.encoder = avcodec_alloc_context3(encoder);
  m.frame = av_frame_alloc();
  m.packet = av_packet_alloc();
  if (m.stream == nullptr || m.encoder == nullptr || m.frame == nullptr || m.packet == nullptr) {
    m.tmp_path.clear();
    m.Release();
    return m.Error("Open", "out of memory");
  }
  AVCodecContext* c = m.encoder;
  c->width = width;
  c->height = height;
  c->pix_fmt = AV_PIX_FMT_YUV420P;
  const AVRational rate = av_d2q(options.fps, 100000);
  c->time_base = av_inv_q(rate);
  c->framerate = rate;
  // A key frame every ~2 s keeps seeking in a long run quick without costing much size.
  c->gop_size = std::max(1, static_cast<int>(std::lround(2.0 * options.fps)));
  // No B-frames: every frame is coded at the stated quantizer (x264 raises B-frames' QP), and
  // packets come out in display order.
  c->max_b_frames = 0;
  // One thread: the machine's cores belong to the servo loop; 1280x360 at 10 fps is cheap.
  c->thread_count = 1;
  // swscale's RGB -> YUV uses BT.601 limited range; say so, so players convert back the same way.
  c->colorspace = AVCOL_SPC_SMPTE170M;
  c->color_range = AVCOL_RANGE_MPEG;
  if (m.format->oformat->flags & AVFMT_GLOBALHEADER) c->flags |= AV_CODEC_FLAG_GLOBAL_HEADER;
  if (x264) {
    av_opt_set(c->priv_data, "preset", "veryfast", 0);
    av_opt_set_int(c->priv_data, "qp", quantizer, 0);
  } else {
    c->flags |= AV_CODEC_FLAG_QSCALE;
    c->global_quality = FF_QP2LAMBDA * quantizer;
    // Without these the encoder would still pick its own (coarser) quantizer for I-frames.
    c->qmin = c->qmax = quantizer;
  }
  rc = avcodec_open2(c, encoder, nullptr);
  if (rc < 0) {
    m.tmp_path.clear();
    m.Release();
    return m.Error("Open", "cannot open encoder '" + codec + "': " + AvError(rc));
  }
  rc = avcodec_parameters_from_context(m.stream->codecpar, c);
  if (rc < 0) {
    m.tmp_path.clear();
    m.Release();
    return m.Error("Open", "cannot set stream parameters: " + AvError(rc));
  }
  m.stream->time_base = c->time_base;
  m.stream->avg_frame_rate = rate;
  rc = avio_open(&m.format->pb, m.tmp_path.c_str(), AVIO_FLAG_WRITE);
  if (rc < 0) {
    const std::string tmp = m.tmp_path.string();
    m.tmp_path.clear();
    m.Release();
    return m.Error("Open", "cannot create '" + tmp + "': " + AvError(rc));
  }
  AVDictionary* muxer_options = nullptr;
  // The index (moov) at the front: a browser can start playing before the whole file arrives.
  av_dict_set(&muxer_options, "movflags", "+faststart", 0);
  rc = avformat_write_header(m.format, &muxer_options);
  av_dict_free(&muxer_options);
  if (rc < 0) {
    m.Release();
    return m.Error("Open", "cannot write the MP4 header: " + AvError(rc));
  }
  m.frame->format = c->pix_fmt;
  m.frame->width = width;
  m.frame->height = height;
  rc = av_frame_get_buffer(m.frame, 0);
  m.sws = sws_getContext(width, height, AV_PIX_FMT_RGB24, width, height, AV_PIX_FMT_YUV420P,
                         SWS_BILINEAR | SWS_ACCURATE_RND, nullptr, nullptr, nullptr);
  if (rc < 0 || m.sws == nullptr) {
    m.Release();
    return m.Error("Open", "cannot allocate the frame converter");
  }
  return {};
}

VideoStatus VideoWriter::AddFrame(const cv::Mat& rgb) {
  Impl& m = *impl_;
  if (!is_open()) return m.Error("AddFrame", "not open");
  if (m.failed) return m.Error("AddFrame", "an earlier write failed");
  if (rgb.type() != CV_8UC3) return m.Error("AddFrame", "expected a CV_8UC3 RGB frame");
  if (rgb.cols != m.width || rgb.rows != m.height) {
    return m.Error("AddFrame", "frame is " + std::to_string(rgb.cols) + "x" +
                                   std::to_string(rgb.rows) + ", the video " +
                                   std::to_string(m.width) + "x" + std::to_string(m.height));
  }
  int rc = av_frame_make_writable(m.frame);  // The encoder may still hold the previous one.
  if (rc < 0) {
    m.failed = true;
    return m.Error("AddFrame", "cannot make the frame writable: " + AvError(rc));
  }
  const std::uint8_t* src[1] = {rgb.data};
  const int src_stride[1] = {static_cast<int>(rgb.step[0])};
  sws_scale(m.sws, src, src_stride, 0, m.height, m.frame->data, m.frame->linesize);
  m.frame->pts = m.next_pts++;
  rc = avcodec_send_frame(m.encoder, m.frame);
  if (rc >= 0) rc = m.Drain();
  if (rc < 0) {
    m.failed = true;
    return m.Error("AddFrame", "encoding or writing failed (disk full?): " + AvError(rc));
  }
  ++m.frames;
  return {};
}

VideoStatus VideoWriter::Close() {
  Impl& m = *impl_;
  if (!is_open()) return m.Error("Close", "not open");
  const auto fail = [&](const std::string& what) {
    VideoStatus status = m.Error("Close", what);
    m.Release();
    return status;
  };
  if (m.failed) return fail("an earlier write failed; the file was discarded");
  if (m.frames == 0) return fail("no frames were added; the file was discarded");
  int rc = avcodec_send_frame(m.encoder, nullptr);  // Flush: no more frames.
  if (rc >= 0) rc = m.Drain();
  if (rc < 0) return fail("flushing the encoder failed: " + AvError(rc));
  rc = av_write_trailer(m.format);
  if (rc < 0) return fail("cannot finish the MP4 (disk full?): " + AvError(rc));
  rc = avio_closep(&m.format->pb);
  if (rc < 0) return fail("cannot close the file: " + AvError(rc));
  std::error_code ec;
  fs::rename(m.tmp_path, m.path, ec);
  if (ec) return fail("cannot rename '" + m.tmp_path.string() + "': " + ec.message());
  m.tmp_path.clear();  // Renamed: Release must not delete it.
  m.Release();
  return {};
}

cv::Mat ComposeVideoFrame(const cv::Mat& global_rgb, const cv::Mat& wrist_rgb,
                          const std::vector<std::string>& lines, int panel_width,
                          int panel_height) {
  panel_height += panel_height % 2;  // yuv420p needs even sizes; 2 * panel_width already is.
  cv::Mat frame(panel_height, 2 * panel_width, CV_8UC3);
  FitInto(global_rgb, panel_width, panel_height)
      .copyTo(frame(cv::Rect(0, 0, panel_width, panel_height)));
  FitInto(wrist_rgb, panel_width, panel_height)
      .copyTo(frame(cv::Rect(panel_width, 0, panel_width, panel_height)));
  return LabelImage(frame, lines);
}

}  // namespace odil::report
