#pragma once
// The report of one servo run (`odil run`, one benchmark trial): what the controller saw at the
// demonstration's bottleneck and at the end, from both cameras, with the object mask and the
// wrist matches drawn; the stage timeline; the controller's errors, matches and compute time
// per step against the control-period budget; the result. docs/report.md.
//
// The inputs are plain data (servo::StepRecord / servo::StageSpan as RunServo returns them,
// images as cv::Mat), so the report needs no simulator and shows only what a real run has too.

#include <filesystem>
#include <limits>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "odil/report/html_report.h"
#include "odil/servo/servo_runner.h"
#include "odil/servo/visual_servo.h"

namespace odil::report {

/// One camera image at one moment, with what perception made of it.
struct CameraView {
  cv::Mat rgb;   ///< CV_8UC3 RGB; empty = not captured.
  cv::Mat mask;  ///< CV_8UC1 object mask (nonzero = object), same size as rgb; empty = none.
};

/// Pixel correspondences between the bottleneck image and the final image of one camera (e.g.
/// perception::HomographyResult's inlier_pixels_bottleneck / inlier_pixels_live).
struct PixelMatches {
  std::vector<cv::Point2f> bottleneck_px;
  std::vector<cv::Point2f> final_px;  ///< Same length as bottleneck_px.
};

struct RunReportInputs {
  std::string title = "odil run";
  std::string controller;  ///< VisualServo::name().

  CameraView bottleneck_global;  ///< The demonstration's bottleneck frames.
  CameraView bottleneck_wrist;
  CameraView final_global;  ///< The last frames of the run.
  CameraView final_wrist;
  PixelMatches wrist_matches;   ///< Inliers of the final wrist frame against the bottleneck.
  PixelMatches global_matches;  ///< Usually empty (ODIL matches wrist images only).

  /// Both cameras when each stage began, when the servo ended and after the replay: shown as a
  /// strip per camera. Images may be empty (that camera not read yet).
  struct KeyFrames {
    std::string label;
    cv::Mat global_rgb;
    cv::Mat wrist_rgb;
    /// What the servo matched on each frame (drawn with DrawShifts); may be empty.
    PixelMatches global_matches;
    PixelMatches wrist_matches;
    /// Appended to one camera's caption, e.g. "frame of t = 5.1 s" when it shows an older frame.
    std::string global_note;
    std::string wrist_note;
  };
  std::vector<KeyFrames> stage_frames;

  std::vector<servo::StepRecord> steps;
  std::vector<servo::StageSpan> stages;

  bool success = false;
  std::string failure_reason;  ///< Shown when !success.
  /// Final errors against the evaluator's ground truth; NaN = not evaluated (a real robot).
  double final_error_translation_mm = std::numeric_limits<double>::quiet_NaN();
  double final_error_rotation_deg = std::numeric_limits<double>::quiet_NaN();

  /// Anything else worth a line in the summary: seed, task, scene, config file...
  std::vector<std::pair<std::string, std::string>> summary;
  /// Other files of the run (video, config, the benchmark's index), relative to the report.
  std::vector<Link> links;

  /// The control period every step must fit in (robot at 10 Hz: 100 ms).
  double step_budget_ms = 100.0;
  /// JPEG at <= 960 px keeps a report of four camera images and two match images near 1 MB.
  ImageOptions image_options{ImageFormat::kJpeg, 85, 960};
};

/// Colour of a stage in bands, timelines and tables (the same everywhere in a report).
std::string StageColor(servo::Stage stage);

/// The stage spans as timeline segments / plot bands.
std::vector<TimelineSegment> StageTimeline(const std::vector<servo::StageSpan>& stages);
std::vector<Band> StageBands(const std::vector<servo::StageSpan>& stages);

/// The run report as an HtmlReport (add sections, or Write it). Throws std::invalid_argument
/// if a mask's size differs from its image's or match lists differ in length (naming which).
HtmlReport BuildRunReport(const RunReportInputs& inputs);

/// BuildRunReport(inputs).Write(path): atomic; throws std::runtime_error naming the path.
void WriteRunReport(const RunReportInputs& inputs, const std::filesystem::path& path);

}  // namespace odil::report
