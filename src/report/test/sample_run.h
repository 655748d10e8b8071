#pragma once
// A synthetic servo run for the report tests and the browser-check sample: camera-like images
// with an object, its mask, matches between bottleneck and final views, and a 3-VS step log.
// No simulator: the report only needs data of the right shape.

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <string>

#include "odil/report/run_report.h"

namespace odil::report::sample {

// A textured table with a box-shaped "object" at (x, y); mask = the object.
inline CameraView SyntheticView(int width, int height, int object_x, int object_y) {
  CameraView view;
  view.rgb.create(height, width, CV_8UC3);
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      const int wood = 150 + static_cast<int>(30 * std::sin(0.05 * c + 0.02 * r));
      view.rgb.at<cv::Vec3b>(r, c) = cv::Vec3b(
          static_cast<uchar>(wood), static_cast<uchar>(wood * 3 / 4), static_cast<uchar>(wood / 2));
    }
  }
  const cv::Rect object(object_x, object_y, width / 5, height / 4);
  cv::rectangle(view.rgb, object, cv::Scalar(40, 90, 200), cv::FILLED);
  for (int i = 0; i < 6; ++i) {  // Some texture on the object, for the matches to sit on.
    cv::line(view.rgb, {object.x, object.y + i * object.height / 6},
             {object.x + object.width, object.y + i * object.height / 6}, cv::Scalar(250, 250, 250),
             2);
  }
  view.mask = cv::Mat::zeros(height, width, CV_8UC1);
  view.mask(object).setTo(255);
  return view;
}

inline RunReportInputs SampleRun(bool success) {
  RunReportInputs in;
  in.title = "odil run: sample <synthetic> task";
  in.controller = "odil";
  in.bottleneck_global = SyntheticView(640, 360, 260, 150);
  in.final_global = SyntheticView(640, 360, 266, 146);
  in.bottleneck_wrist = SyntheticView(424, 240, 150, 80);
  in.final_wrist = SyntheticView(424, 240, 158, 86);
  for (int i = 0; i < 40; ++i) {
    const cv::Point2f p(160.0f + static_cast<float>(i % 8) * 9.0f,
                        84.0f + static_cast<float>(i / 8) * 11.0f);
    in.wrist_matches.bottleneck_px.push_back(p);
    in.wrist_matches.final_px.push_back(p + cv::Point2f(8.0f, 6.0f));
  }
  using servo::Stage;
  const double dt = 0.1;
  const int n1 = 12, n2 = 25, n3 = 30;
  for (int k = 0; k < n1 + n2 + n3; ++k) {
    servo::StepRecord s;
    s.t_s = k * dt;
    s.stage = k < n1 ? Stage::kStage1 : (k < n1 + n2 ? Stage::kStage2 : Stage::kStage3);
    s.error_translation_m = 0.12 * std::exp(-0.06 * k);
    s.error_rotation_rad = 0.3 * std::exp(-0.05 * k);
    s.used_global = s.stage == Stage::kStage1;
    s.used_wrist = s.stage != Stage::kStage1;
    s.wrist_matches = s.used_wrist ? 80 + (k * 7) % 23 : 0;
    s.wrist_inliers = s.used_wrist ? 40 + (k * 5) % 17 : 0;
    s.global_ms = s.used_global ? 60.0 + 8.0 * std::sin(k) : 0.0;
    s.wrist_ms = s.used_wrist ? 25.0 + 6.0 * std::cos(k) : 0.0;
    s.compute_ms = (s.used_global ? s.global_ms : s.wrist_ms) + 3.0;
    if (k == 3) s.compute_ms = 130.0;  // One step over the budget, as a real run may have.
    if (k == n1) s.event = "stage 1 -> stage 2 (prior accepted)";
    if (k == n1 + n2) s.event = "stage 2 -> stage 3 & <homography> ok";
    in.steps.push_back(s);
  }
  in.stages = {{Stage::kStage1, 0.0, n1 * dt},
               {Stage::kStage2, n1 * dt, (n1 + n2) * dt},
               {Stage::kStage3, (n1 + n2) * dt, (n1 + n2 + n3 - 1) * dt}};
  in.success = success;
  if (!success) in.failure_reason = "wrist object lost: 3 < 12 inliers & no <recovery>";
  in.final_error_translation_mm = 1.73;
  in.final_error_rotation_deg = 0.62;
  in.summary = {{"seed", "7"}, {"task", "sample"}};
  in.links = {{"video of the run", "run.mp4"}, {"benchmark index", "../index.html"}};
  return in;
}

}  // namespace odil::report::sample
