#include "odil/report/html_report.h"

#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "odil/report/encoding.h"

namespace odil::report {
namespace {

// No fetch of any kind is allowed: images must be data: URIs, styles and the self-check inline.
// A report that accidentally referenced a file or URL would fail the browser check with a CSP
// console error instead of silently depending on it.
constexpr const char* kCsp =
    "default-src 'none'; img-src data:; style-src 'unsafe-inline'; script-src 'unsafe-inline'";

constexpr const char* kCss = R"css(
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:1.5em auto;
max-width:1600px;padding:0 1em;color:#222}
h1{font-size:1.5em;margin-bottom:.3em}h2{font-size:1.15em;margin-top:1.6em;
border-bottom:1px solid #ddd;padding-bottom:.2em}
.result{padding:.6em 1em;border-radius:4px;font-weight:bold;margin:.8em 0}
.result.ok{background:#e3f5e1;color:#1e6b1e}.result.fail{background:#fbe3e1;color:#9b1c12}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ddd;padding:.25em .6em;
text-align:left;font-size:.92em}th{background:#f3f3f3}td.num{text-align:right;
font-variant-numeric:tabular-nums}caption{caption-side:top;text-align:left;font-weight:bold;
padding:.3em 0}
.row{display:flex;flex-wrap:wrap;gap:12px;align-items:flex-start}
figure{margin:0}figure img{max-width:100%;height:auto;display:block;border:1px solid #ccc}
figcaption{font-size:.9em;color:#444;margin-top:.2em}
.placeholder{width:320px;height:180px;display:flex;align-items:center;justify-content:center;
background:#eee;color:#777;border:1px dashed #bbb}
svg.odil-plot{display:block;margin:.4em 0;max-width:100%;height:auto;font-family:inherit}
ul.links li{margin:.15em 0}
)css";

// Runs once the page has loaded (images decoded). Logs to the console only on failure, so the
// browser check can treat any console line as an error.
constexpr const char* kSelfCheck = R"js(
(function () {
  function check() {
    var body = document.body, problems = [];
    var images = document.images;
    for (var i = 0; i < images.length; ++i) {
      if (!images[i].complete || images[i].naturalWidth === 0)
        problems.push('image ' + i + ' (' + images[i].alt + ') did not decode');
    }
    var plots = document.querySelectorAll('svg.odil-plot');
    for (var j = 0; j < plots.length; ++j) {
      var drawn = plots[j].querySelectorAll('polyline, circle, rect.segment').length;
      var box = plots[j].getBoundingClientRect();
      if (drawn === 0 || box.width <= 0 || box.height <= 0)
        problems.push('plot ' + j + ' is empty');
    }
    var want_images = Number(body.dataset.expectedImages);
    var want_plots = Number(body.dataset.expectedPlots);
    if (images.length !== want_images)
      problems.push('expected ' + want_images + ' images, found ' + images.length);
    if (plots.length !== want_plots)
      problems.push('expected ' + want_plots + ' plots, found ' + plots.length);
    if (problems.length === 0) {
      body.dataset.selfcheck = 'ok ' + images.length + ' ' + plots.length;
    } else {
      body.dataset.selfcheck = 'fail: ' + problems.join('; ');
      console.error('odil report self-check failed: ' + problems.join('; '));
    }
  }
  if (document.readyState === 'complete') check();
  else window.addEventListener('load', check);
})();
)js";

bool IsNumber(const std::string& text) {
  if (text.empty()) return false;
  char* end = nullptr;
  std::strtod(text.c_str(), &end);
  return *end == '\0';
}

bool IsRelativeHref(const std::string& href) {
  if (href.empty() || href[0] == '/' || href[0] == '\\') return false;
  // A ':' before any '/', '?' or '#' starts a URL scheme (http:, file:, javascript:, C:).
  const std::size_t colon = href.find(':');
  return colon == std::string::npos || href.find_first_of("/?#") < colon;
}

void AppendFigure(std::string& out, const CaptionedImage& image, const ImageOptions& options,
                  int& image_count) {
  out += "<figure>";
  if (image.image.empty()) {
    out += "<div class=\"placeholder\">not captured</div>";
  } else {
    out += "<img alt=\"" + HtmlEscape(image.caption) + "\" src=\"" +
           ImageDataUri(image.image, options) + "\">";
    ++image_count;
  }
  if (!image.caption.empty()) out += "<figcaption>" + HtmlEscape(image.caption) + "</figcaption>";
  out += "</figure>";
}

}  // namespace

std::string ImageDataUri(const cv::Mat& image, const ImageOptions& options) {
  if (image.empty()) throw std::invalid_argument("ImageDataUri: the image is empty");
  if (image.type() != CV_8UC3 && image.type() != CV_8UC1) {
    throw std::invalid_argument("ImageDataUri: expected CV_8UC3 (RGB) or CV_8UC1, got type " +
                                std::to_string(image.type()));
  }
  if (options.format == ImageFormat::kJpeg &&
      (options.jpeg_quality < 1 || options.jpeg_quality > 100)) {
    throw std::invalid_argument("ImageDataUri: jpeg_quality must be in 1..100, got " +
                                std::to_string(options.jpeg_quality));
  }
  cv::Mat scaled = image;
  if (options.max_width_px > 0 && image.cols > options.max_width_px) {
    const int h = std::max(1, image.rows * options.max_width_px / image.cols);
    // INTER_AREA averages the source pixels, which keeps thin drawn lines visible.
    cv::resize(image, scaled, cv::Size(options.max_width_px, h), 0, 0, cv::INTER_AREA);
  }
  cv::Mat encoded_input;
  if (scaled.channels() == 3) {
    cv::cvtColor(scaled, encoded_input, cv::COLOR_RGB2BGR);  // OpenCV encoders expect BGR.
  } else {
    encoded_input = scaled;
  }
  std::vector<std::uint8_t> bytes;
  const bool jpeg = options.format == ImageFormat::kJpeg;
  std::vector<int> params;
  if (jpeg) params = {cv::IMWRITE_JPEG_QUALITY, options.jpeg_quality};
  bool ok = false;
  try {
    ok = cv::imencode(jpeg ? ".jpg" : ".png", encoded_input, bytes, params);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(std::string("ImageDataUri: OpenCV could not encode: ") + e.what());
  }
  if (!ok) throw std::runtime_error("ImageDataUri: OpenCV could not encode the image");
  return std::string(jpeg ? "data:image/jpeg;base64," : "data:image/png;base64,") +
         Base64Encode(bytes);
}

HtmlReport::HtmlReport(std::string title) : title_(std::move(title)) {
  body_ += "<h1>" + HtmlEscape(title_) + "</h1>\n";
}

HtmlReport& HtmlReport::AddHeading(const std::string& text) {
  body_ += "<h2>" + HtmlEscape(text) + "</h2>\n";
  return *this;
}

HtmlReport& HtmlReport::AddParagraph(const std::string& text) {
  body_ += "<p>" + HtmlEscape(text) + "</p>\n";
  return *this;
}

HtmlReport& HtmlReport::AddResult(bool success, const std::string& detail) {
  body_ += std::string("<div class=\"result ") + (success ? "ok" : "fail") + "\">" +
           (success ? "success" : "failed");
  if (!detail.empty()) body_ += ": " + HtmlEscape(detail);
  body_ += "</div>\n";
  return *this;
}

HtmlReport& HtmlReport::AddKeyValues(
    const std::vector<std::pair<std::string, std::string>>& items) {
  body_ += "<table class=\"kv\">\n";
  for (const auto& [key, value] : items) {
    body_ += "<tr><th>" + HtmlEscape(key) + "</th><td>" + HtmlEscape(value) + "</td></tr>\n";
  }
  body_ += "</table>\n";
  return *this;
}

HtmlReport& HtmlReport::AddImage(const CaptionedImage& image, const ImageOptions& options) {
  return AddImageRow({image}, options);
}

HtmlReport& HtmlReport::AddImageRow(const std::vector<CaptionedImage>& images,
                                    const ImageOptions& options) {
  body_ += "<div class=\"row\">";
  for (const CaptionedImage& image : images) AppendFigure(body_, image, options, image_count_);
  body_ += "</div>\n";
  return *this;
}

HtmlReport& HtmlReport::AddTable(const Table& table) {
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    if (table.rows[r].size() != table.header.size()) {
      throw std::invalid_argument("HtmlReport::AddTable('" + table.caption + "'): row " +
                                  std::to_string(r) + " has " +
                                  std::to_string(table.rows[r].size()) + " cells, the header " +
                                  std::to_string(table.header.size()));
    }
  }
  body_ += "<table>";
  if (!table.caption.empty()) body_ += "<caption>" + HtmlEscape(table.caption) + "</caption>";
  body_ += "\n<tr>";
  for (const std::string& h : table.header) body_ += "<th>" + HtmlEscape(h) + "</th>";
  body_ += "</tr>\n";
  for (const auto& row : table.rows) {
    body_ += "<tr>";
    for (const std::string& cell : row) {
      // Right-align numbers so columns of figures line up.
      body_ += (IsNumber(cell) ? "<td class=\"num\">" : "<td>") + HtmlEscape(cell) + "</td>";
    }
    body_ += "</tr>\n";
  }
  body_ += "</table>\n";
  return *this;
}

HtmlReport& HtmlReport::AddPlot(const LinePlot& plot) {
  body_ += RenderSvgPlot(plot) + "\n";
  ++plot_count_;
  return *this;
}

HtmlReport& HtmlReport::AddTimeline(const std::vector<TimelineSegment>& segments,
                                    const std::string& caption) {
  if (!caption.empty()) body_ += "<p class=\"caption\">" + HtmlEscape(caption) + "</p>\n";
  body_ += RenderSvgTimeline(segments) + "\n";
  ++plot_count_;
  return *this;
}

HtmlReport& HtmlReport::AddLinks(const std::vector<Link>& links) {
  for (const Link& link : links) {
    if (!IsRelativeHref(link.href)) {
      throw std::invalid_argument("HtmlReport::AddLinks: '" + link.href +
                                  "' is not a relative path (reports link only to files beside "
                                  "them, so a folder of reports can be moved or archived)");
    }
  }
  body_ += "<ul class=\"links\">\n";
  for (const Link& link : links) {
    body_ += "<li><a href=\"" + HtmlEscape(link.href) + "\">" +
             HtmlEscape(link.text.empty() ? link.href : link.text) + "</a></li>\n";
  }
  body_ += "</ul>\n";
  return *this;
}

std::string HtmlReport::ToHtml() const {
  std::string html;
  html.reserve(body_.size() + 4096);
  html += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  html += "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n";
  html += std::string("<meta http-equiv=\"Content-Security-Policy\" content=\"") + kCsp + "\">\n";
  html += "<title>" + HtmlEscape(title_) + "</title>\n<style>" + kCss + "</style>\n</head>\n";
  html += "<body data-expected-images=\"" + std::to_string(image_count_) +
          "\" data-expected-plots=\"" + std::to_string(plot_count_) +
          "\" data-selfcheck=\"pending\">\n";
  html += body_;
  html += std::string("<script>") + kSelfCheck + "</script>\n</body>\n</html>\n";
  return html;
}

void HtmlReport::Write(const std::filesystem::path& path) const {
  WriteFileAtomically(path, ToHtml());
}

void WriteFileAtomically(const std::filesystem::path& path, const std::string& content) {
  namespace fs = std::filesystem;
  const auto fail = [&](const std::string& what) {
    throw std::runtime_error("cannot write '" + path.string() + "': " + what);
  };
  const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(parent, ec)) fail("folder '" + parent.string() + "' does not exist");
  if (fs::is_directory(path, ec)) fail("it is a folder");
  // Same folder as the target, so the rename is atomic (same file system); the pid keeps two
  // processes writing the same report from sharing a temporary file.
  const fs::path tmp =
      parent / ("." + path.filename().string() + ".tmp" + std::to_string(::getpid()));
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out)
      fail(std::string("cannot create a file in '") + parent.string() + "' (" +
           std::strerror(errno) + ")");
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.close();
    if (!out) {
      fs::remove(tmp, ec);
      fail("write failed (disk full?)");
    }
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    fail("rename from '" + tmp.string() + "' failed: " + ec.message());
  }
}

}  // namespace odil::report
