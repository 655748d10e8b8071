#pragma once
// HtmlReport: builds one self-contained HTML page (docs/report.md). Everything is inline: CSS,
// images as base64 data: URIs, plots as SVG drawn by svg_plot.h, and one small self-check
// script. A Content-Security-Policy forbids every external fetch, so a report that works once
// works offline and forever; links to other reports are relative paths (navigation, not fetch).
//
//   HtmlReport r("odil run: insert peg");
//   r.AddResult(false, "wrist object lost in stage 2");
//   r.AddKeyValues({{"controller", "odil"}, {"seed", "3"}});
//   r.AddImageRow({{bottleneck, "bottleneck (wrist)"}, {final, "final (wrist)"}});
//   r.AddPlot(plot);
//   r.Write("out/run/report.html");   // atomic: temporary name, then rename
//
// All text is HTML-escaped. The self-check (run on the page's load event) sets
// <body data-selfcheck="ok N_IMAGES N_PLOTS"> when every <img> decoded (naturalWidth > 0), every
// svg.odil-plot has drawn content, and the counts equal those the builder wrote
// (data-expected-images / data-expected-plots); otherwise "fail: ..." and a console.error.

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "odil/report/svg_plot.h"

namespace odil::report {

enum class ImageFormat { kPng, kJpeg };

struct ImageOptions {
  /// PNG is lossless (masks and thin match lines stay crisp); JPEG is ~5-10x smaller for
  /// camera images, which matters when a benchmark writes hundreds of reports.
  ImageFormat format = ImageFormat::kPng;
  int jpeg_quality = 85;  ///< 1..100; 85 keeps drawn lines legible at a fraction of PNG's size.
  /// Downscale (keeping the aspect ratio) to at most this width before encoding; 0 = never.
  int max_width_px = 0;
};

/// Encodes a CV_8UC3 RGB (or CV_8UC1 grey) image as a data: URI. Throws std::invalid_argument
/// for an empty image or another pixel type, std::runtime_error if OpenCV cannot encode it.
std::string ImageDataUri(const cv::Mat& image, const ImageOptions& options = {});

struct CaptionedImage {
  cv::Mat image;  ///< CV_8UC3 RGB or CV_8UC1; an empty Mat shows a "not captured" placeholder.
  std::string caption;
};

struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;  ///< Each row as long as the header.
  std::string caption;
};

struct Link {
  std::string text;
  std::string href;  ///< Relative path, e.g. "trial_003/report.html" or "run.mp4".
};

class HtmlReport {
 public:
  explicit HtmlReport(std::string title);

  /// A section heading (<h2>).
  HtmlReport& AddHeading(const std::string& text);
  HtmlReport& AddParagraph(const std::string& text);
  /// A prominent banner: "success" in green, or "failed" in red with the reason.
  HtmlReport& AddResult(bool success, const std::string& detail);
  /// A two-column table of names and values.
  HtmlReport& AddKeyValues(const std::vector<std::pair<std::string, std::string>>& items);
  HtmlReport& AddImage(const CaptionedImage& image, const ImageOptions& options = {});
  /// Images side by side (wrapping on narrow screens), each with its caption.
  HtmlReport& AddImageRow(const std::vector<CaptionedImage>& images,
                          const ImageOptions& options = {});
  /// Throws std::invalid_argument if a row's length differs from the header's.
  HtmlReport& AddTable(const Table& table);
  HtmlReport& AddPlot(const LinePlot& plot);
  HtmlReport& AddTimeline(const std::vector<TimelineSegment>& segments,
                          const std::string& caption = "");
  /// Throws std::invalid_argument for an href that is not a relative path (a URL scheme such as
  /// http: or javascript:, or a leading '/'): a report must stay valid when its folder moves.
  HtmlReport& AddLinks(const std::vector<Link>& links);

  /// Number of <img> and svg.odil-plot elements written so far (what the self-check expects).
  int image_count() const { return image_count_; }
  int plot_count() const { return plot_count_; }

  std::string ToHtml() const;
  /// Writes ToHtml() to `path` atomically: into a temporary file in the same folder, then
  /// renamed, so a reader never sees half a report. Throws std::runtime_error naming the path
  /// (missing folder, permissions, disk full); the temporary file is removed on failure.
  void Write(const std::filesystem::path& path) const;

 private:
  std::string title_;
  std::string body_;
  int image_count_ = 0;
  int plot_count_ = 0;
};

/// Writes `content` to `path` through a temporary file + rename (see HtmlReport::Write).
void WriteFileAtomically(const std::filesystem::path& path, const std::string& content);

}  // namespace odil::report
