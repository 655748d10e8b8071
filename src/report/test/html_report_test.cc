#include "odil/report/html_report.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>
#include <string>

#include "odil/report/encoding.h"

namespace odil::report {
namespace {

namespace fs = std::filesystem;

int Count(const std::string& text, const std::string& needle) {
  int n = 0;
  for (std::size_t p = text.find(needle); p != std::string::npos; p = text.find(needle, p + 1)) {
    ++n;
  }
  return n;
}

// A 97x61 RGB image with a different value in every channel of every pixel position pattern,
// so a channel swap or a shift shows up.
cv::Mat TestImage() {
  cv::Mat rgb(61, 97, CV_8UC3);
  for (int r = 0; r < rgb.rows; ++r) {
    for (int c = 0; c < rgb.cols; ++c) {
      rgb.at<cv::Vec3b>(r, c) = cv::Vec3b(static_cast<uchar>(c * 2), static_cast<uchar>(r * 4),
                                          static_cast<uchar>((r * 7 + c * 3) % 256));
    }
  }
  return rgb;
}

// Decodes a data: URI back into an RGB image (the inverse of ImageDataUri).
cv::Mat DecodeDataUri(const std::string& uri) {
  const std::size_t comma = uri.find(',');
  const std::vector<std::uint8_t> bytes = Base64Decode(uri.substr(comma + 1));
  cv::Mat bgr = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  if (bgr.channels() == 3) cv::cvtColor(bgr, bgr, cv::COLOR_BGR2RGB);
  return bgr;
}

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class HtmlReportFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::path(::testing::TempDir()) /
           ("odil_report_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST(ImageDataUri, PngRoundTripIsExactAndKeepsRgbOrder) {
  const cv::Mat rgb = TestImage();
  const std::string uri = ImageDataUri(rgb);
  ASSERT_EQ(uri.rfind("data:image/png;base64,", 0), 0u);
  const cv::Mat back = DecodeDataUri(uri);
  ASSERT_EQ(back.type(), CV_8UC3);
  ASSERT_EQ(back.size(), rgb.size());
  EXPECT_EQ(cv::norm(back, rgb, cv::NORM_INF), 0.0);
}

TEST(ImageDataUri, JpegIsCloseAndDownscaleKeepsAspect) {
  cv::Mat big;
  cv::resize(TestImage(), big, cv::Size(970, 610), 0, 0, cv::INTER_LINEAR);
  ImageOptions jpeg{ImageFormat::kJpeg, 90, 485};
  const std::string uri = ImageDataUri(big, jpeg);
  ASSERT_EQ(uri.rfind("data:image/jpeg;base64,", 0), 0u);
  const cv::Mat back = DecodeDataUri(uri);
  ASSERT_EQ(back.cols, 485);
  ASSERT_EQ(back.rows, 305);
  cv::Mat expected;
  cv::resize(big, expected, back.size(), 0, 0, cv::INTER_AREA);
  // JPEG at quality 90 on this smooth ramp: measured ~40 dB; 30 dB still rejects a channel swap
  // (~10 dB) or a wrong orientation.
  constexpr double kMinPsnrDb = 30.0;
  EXPECT_GT(cv::PSNR(back, expected), kMinPsnrDb);
  EXPECT_LT(uri.size(), ImageDataUri(big).size());  // The point of the JPEG option.
}

TEST(ImageDataUri, RejectsBadImages) {
  EXPECT_THROW(ImageDataUri(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(ImageDataUri(cv::Mat(4, 4, CV_32FC1, 0.5f)), std::invalid_argument);
  EXPECT_THROW(ImageDataUri(TestImage(), {ImageFormat::kJpeg, 0, 0}), std::invalid_argument);
}

TEST(HtmlReport, EscapesAllText) {
  HtmlReport r("<title> & \"quotes\"");
  r.AddHeading("<h>");
  r.AddParagraph("<script>alert('x')</script>");
  r.AddResult(false, "IK <timeout> & retry");
  r.AddKeyValues({{"<k>", "<v>"}});
  r.AddTable({{"<col>"}, {{"<cell>"}}, "<caption>"});
  r.AddImage({TestImage(), "<caption \"q\">"});
  r.AddLinks({{"<text>", "trial_1/report.html?a=1&b=2"}});
  const std::string html = r.ToHtml();
  // The only raw tags are ours: exactly one <script> (the self-check), no <h>, <k>, ...
  EXPECT_EQ(Count(html, "<script>"), 1);
  for (const char* raw : {"<h>", "<k>", "<v>", "<col>", "<cell>", "<caption><caption>", "<text>",
                          "<timeout>", "<title> &", "<caption \""}) {
    EXPECT_EQ(html.find(raw), std::string::npos) << raw;
  }
  EXPECT_NE(html.find("&lt;title&gt; &amp; &quot;quotes&quot;"), std::string::npos);
  EXPECT_NE(html.find("failed: IK &lt;timeout&gt; &amp; retry"), std::string::npos);
  EXPECT_NE(html.find("alt=\"&lt;caption &quot;q&quot;&gt;\""), std::string::npos);
  EXPECT_NE(html.find("href=\"trial_1/report.html?a=1&amp;b=2\""), std::string::npos);
}

TEST(HtmlReport, IsSelfContained) {
  HtmlReport r("self-contained");
  r.AddImageRow({{TestImage(), "a"}, {TestImage(), "b"}});
  LinePlot plot;
  plot.series.push_back({"s", {0, 1, 2}, {0, 1, 4}, ""});
  r.AddPlot(plot);
  const std::string html = r.ToHtml();
  // Every src= is a data: URI; nothing is fetched (the CSP forbids it too). (A plain scan:
  // std::regex recurses per character and overflows the stack on a base64 image.)
  int sources = 0;
  for (std::size_t p = html.find("src=\""); p != std::string::npos;
       p = html.find("src=\"", p + 1)) {
    EXPECT_EQ(html.compare(p + 5, 11, "data:image/"), 0) << html.substr(p, 40);
    ++sources;
  }
  EXPECT_EQ(sources, 2);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  // The one http:// is the SVG namespace name, which is an identifier, never fetched.
  EXPECT_EQ(Count(html, "http://"), Count(html, "xmlns=\"http://www.w3.org/2000/svg\""));
  EXPECT_NE(html.find("Content-Security-Policy"), std::string::npos);
  EXPECT_NE(html.find("default-src 'none'"), std::string::npos);
}

TEST(HtmlReport, CountsWhatTheSelfCheckExpects) {
  HtmlReport r("counts");
  EXPECT_EQ(r.image_count(), 0);
  r.AddImageRow({{TestImage(), "a"}, {cv::Mat(), "missing"}, {TestImage(), "c"}});
  LinePlot plot;
  plot.series.push_back({"s", {0, 1}, {0, 1}, ""});
  r.AddPlot(plot);
  r.AddTimeline({{0.0, 1.0, "stage 1", "#4e79a7"}});
  EXPECT_EQ(r.image_count(), 2);  // The missing image is a placeholder, not an <img>.
  EXPECT_EQ(r.plot_count(), 2);
  const std::string html = r.ToHtml();
  EXPECT_EQ(Count(html, "<img "), 2);
  EXPECT_EQ(Count(html, "not captured"), 1);
  EXPECT_EQ(Count(html, "<svg class=\"odil-plot"), 2);
  EXPECT_NE(html.find("data-expected-images=\"2\" data-expected-plots=\"2\""), std::string::npos);
  EXPECT_NE(html.find("data-selfcheck=\"pending\""), std::string::npos);
}

TEST(HtmlReport, RejectsRaggedTablesAndAbsoluteLinks) {
  HtmlReport r("bad input");
  EXPECT_THROW(r.AddTable({{"a", "b"}, {{"1", "2"}, {"3"}}, "t"}), std::invalid_argument);
  for (const char* href : {"https://example.com/x.html", "/abs/report.html", "javascript:x()",
                           "file:///tmp/a.html", "C:\\x.html", ""}) {
    EXPECT_THROW(r.AddLinks({{"x", href}}), std::invalid_argument) << href;
  }
  EXPECT_NO_THROW(r.AddLinks({{"trial", "trial_0001/report.html"},
                              {"up", "../index.html"},
                              {"video", "run.mp4"},
                              {"anchor", "a.html#x:y"}}));
}

TEST_F(HtmlReportFiles, WriteIsAtomicAndLeavesNoTemporaryFile) {
  HtmlReport r("written");
  r.AddParagraph("hello");
  const fs::path path = dir_ / "report.html";
  {
    std::ofstream old(path);
    old << "old content";
  }
  r.Write(path);
  EXPECT_EQ(ReadFile(path), r.ToHtml());
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir_)) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1);
}

TEST_F(HtmlReportFiles, WriteNamesTheProblem) {
  HtmlReport r("unwritable");
  const fs::path missing = dir_ / "no_such_folder" / "report.html";
  try {
    r.Write(missing);
    ADD_FAILURE() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(missing.string()), std::string::npos) << what;
    EXPECT_NE(what.find("does not exist"), std::string::npos) << what;
  }
  EXPECT_THROW(r.Write(dir_), std::runtime_error);  // A folder, not a file.
}

}  // namespace
}  // namespace odil::report
