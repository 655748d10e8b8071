// odil pose: the stage-two relative pose (perception::WristPoseEstimator, paper Section III-D)
// between two RGB-D frames of the user's own camera, printed as JSON. Frame 0 plays the
// bottleneck image I^B_Cw (its mask, if given, is the unidirectional filter), frame 1 the
// current image I_Cw. For debugging a camera set-up: are the depth units, the intrinsics and
// the texture good enough for stage two?

#include <cmath>
#include <cstdio>
#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "commands.h"
#include "odil/perception/wrist_pose_estimator.h"
#include "odil/trial/trial.h"
#include "pose_json.h"
#include "rgbd_files.h"

namespace odil::app {

namespace {

struct PoseArgs {
  std::string rgb0, depth0, rgb1, depth1, mask0;
  std::string intrinsics;
  double depth_scale_m = 0.001;  // RealSense Z16: 1 unit = 1 mm.
  double max_depth_m = 0.0;      // 0: the estimator's default.
  std::string feature = "sift";
  bool feature_given = false;
  bool no_ransac = false;
  std::string config;
};

// Exit status of a run whose inputs were fine but whose estimate failed (too few matches, ...):
// distinct from 1 (bad input) so scripts can tell them apart; the JSON is printed either way.
constexpr int kEstimateFailedExitCode = 2;

void Run(const PoseArgs& args) {
  // The config's stage-two options (servo.wrist), then the flags given explicitly; read first so
  // that a bad file is refused before any image is.
  perception::WristPoseEstimatorOptions options = LoadConfigOrDefaults(args.config).servo.wrist;
  const cv::Size size0 = ReadImageSize(args.rgb0, "--rgb0");
  const camera::Intrinsics K =
      ParseIntrinsics(args.intrinsics, size0.width, size0.height, "--intrinsics");
  const camera::RgbdFrame frame0 =
      LoadRgbdFrame(args.rgb0, "--rgb0", args.depth0, "--depth0", K, args.depth_scale_m);
  const cv::Size size1 = ReadImageSize(args.rgb1, "--rgb1");
  if (size1 != size0) {
    throw std::runtime_error("--rgb1: " + args.rgb1 + " is " + std::to_string(size1.width) + "x" +
                             std::to_string(size1.height) + " but --rgb0 " + args.rgb0 + " is " +
                             std::to_string(size0.width) + "x" + std::to_string(size0.height) +
                             " (both frames must come from the same camera and resolution)");
  }
  const camera::RgbdFrame frame1 =
      LoadRgbdFrame(args.rgb1, "--rgb1", args.depth1, "--depth1", K, args.depth_scale_m);
  // Without a mask the whole of frame 0 is "the object": every match is kept.
  const cv::Mat mask0 = args.mask0.empty() ? cv::Mat(size0, CV_8UC1, cv::Scalar(255))
                                           : LoadMask(args.mask0, "--mask0", size0);

  if (args.feature_given || args.config.empty()) options.features.type = args.feature;
  if (args.no_ransac) {
    options.use_ransac = false;
    options.use_weights = false;
  }
  if (args.max_depth_m > 0.0) options.max_depth_m = args.max_depth_m;
  options.Validate();
  perception::WristPoseEstimator estimator(frame0, mask0, options);
  const perception::WristEstimate e = estimator.Estimate(frame1);

  const perception::WristEstimateTiming& t = e.timing;
  nlohmann::json j = {
      {"format", "odil.pose"},
      {"version", 1},
      {"note",
       "X_C1C0: camera 0's pose in camera 1's frame (p_C1 = X_C1C0 p_C0 for a static point), "
       "the stage-two estimate with frame 0 as the bottleneck (docs/stage2.md)."},
      {"status", perception::ToString(e.status)},
      {"ok", e.ok()},
      {"message", e.message},
      {"feature", options.features.type},
      {"matcher", options.matcher.type},
      {"ransac_and_weights", options.use_ransac && options.use_weights},
      {"intrinsics", IntrinsicsToJson(K)},
      {"depth_scale_m_per_unit", args.depth_scale_m},
      {"X_C1C0", PoseToJson(e.X_CwCwB)},
      {"translation_m", e.X_CwCwB.translation().norm()},
      {"rotation_deg", geometry::RotationDistance(geometry::Pose(), e.X_CwCwB) * 180.0 / M_PI},
      {"features", {{"frame0", e.num_bottleneck_features}, {"frame1", e.num_live_features}}},
      {"usable_frame0_features", estimator.num_usable_bottleneck_features()},
      {"raw_matches", e.num_raw_matches},
      {"matches", e.num_unidirectional},
      {"valid_depth", e.num_valid_depth},
      {"inliers", e.num_inliers},
      {"inlier_rmse_m", e.inlier_rmse_m},
      {"ransac_iterations", e.ransac_iterations},
      {"timing_ms",
       {{"features", t.features_ms},
        {"matching", t.matching_ms},
        {"lifting", t.lifting_ms},
        {"ransac", t.ransac_ms},
        {"total", t.total_ms}}}};
  std::printf("%s\n", j.dump(2).c_str());
  std::fflush(stdout);
  if (!e.ok()) {
    std::fprintf(stderr, "odil pose: estimate failed: %s: %s\n", perception::ToString(e.status),
                 e.message.c_str());
    throw CLI::RuntimeError(kEstimateFailedExitCode);
  }
}

}  // namespace

void RegisterPoseCommand(CLI::App& app) {
  auto args = std::make_shared<PoseArgs>();
  CLI::App* cmd = app.add_subcommand(
      "pose",
      "Stage-two relative pose between two RGB-D frames (SIFT/ORB/AKAZE + depth + Kabsch + "
      "RANSAC), printed as JSON; exit 2 if the estimate fails");
  cmd->add_option("--rgb0", args->rgb0,
                  "Frame 0 (the reference, e.g. the bottleneck): 8-bit RGB PNG")
      ->required();
  cmd->add_option("--depth0", args->depth0, "Frame 0: 16-bit depth PNG registered to --rgb0")
      ->required();
  cmd->add_option("--rgb1", args->rgb1, "Frame 1 (the current image): 8-bit RGB PNG")->required();
  cmd->add_option("--depth1", args->depth1, "Frame 1: 16-bit depth PNG registered to --rgb1")
      ->required();
  cmd->add_option("--intrinsics", args->intrinsics,
                  "fx,fy,cx,cy in pixels of the colour image (shared by both frames)")
      ->required();
  cmd->add_option("--depth-scale", args->depth_scale_m,
                  "Metres per depth unit (RealSense: 0.001; D405 at 0.1 mm: 0.0001)")
      ->capture_default_str();
  cmd->add_option("--max-depth", args->max_depth_m,
                  "Ignore depth beyond this (m); default 1.0, tuned for a wrist D405")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--mask0", args->mask0,
                  "Object mask of frame 0 (8-bit PNG, nonzero = object); default: whole image");
  CLI::Option* feature = cmd->add_option("--feature", args->feature, "Detector")
                             ->check(CLI::IsMember({"sift", "orb", "akaze"}))
                             ->capture_default_str();
  cmd->add_flag("--no-ransac", args->no_ransac,
                "One unweighted Kabsch over all matches (the paper's Table I protocol)");
  AddConfigOption(*cmd, &args->config)
      ->description(
          "YAML configuration (docs/config.md): its servo.wrist section (features, "
          "matcher, RANSAC, depth range) is used; --feature, --no-ransac and "
          "--max-depth override it");
  cmd->callback([args, feature] {
    args->feature_given = feature->count() > 0;
    Run(*args);
  });
}

}  // namespace odil::app
