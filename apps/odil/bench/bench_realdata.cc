// odil bench realdata: the wrist-camera relative-pose estimators on real RGB-D pairs of the
// visp-rbt-apriltag sequence (a hand-held RealSense, 640x480, with an AprilTag-board camera pose
// per frame; /work/shared/data/visp-rbt-apriltag/README.md). Stage two
// (perception::WristPoseEstimator, SIFT / ORB / AKAZE, with and without RANSAC + weights) gives
// δ = X_C1C0; stage three (perception::HomographyEstimator) gives its rotation. Both are scored
// against the AprilTag ground truth: error distributions (median, p90, max) and failure rates.
// docs/bench-matchers.md lists the caveats (depth reads ~2% far, tag-pose noise).

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "bench_report.h"
#include "commands.h"
#include "odil/config/output_dir.h"
#include "odil/geometry/so3.h"
#include "odil/perception/homography_estimator.h"
#include "odil/perception/wrist_pose_estimator.h"
#include "odil/trial/trial.h"
#include "pose_metrics.h"
#include "rgbd_files.h"

namespace odil::app {

namespace {

namespace fs = std::filesystem;
using geometry::Pose;

struct BenchRealdataArgs {
  std::string data;
  int pairs = 40;
  double max_depth_m = 2.0;
  double depth_factor = 1.0;
  std::string out;
  bool force = false;
  std::string config;
};

// Frame gaps of the pairs, cycled: from consecutive frames (~1 cm, ~0.6° apart, median) to 20
// frames apart (~7 cm, ~5°; at most 12 cm, 9°), the displacements stage two sees near the
// bottleneck.
constexpr int kFrameGaps[] = {1, 5, 10, 20};

struct Dataset {
  fs::path root;
  camera::Intrinsics K;
  double depth_scale_m = 0.001;
  std::map<int, Pose> X_GC;  // Camera pose in the AprilTag grid frame G, per frame index.
};

[[noreturn]] void DataError(const fs::path& file, const std::string& what) {
  throw std::runtime_error("--data: " + file.string() + ": " + what);
}

Dataset LoadDataset(const std::string& path) {
  Dataset d;
  d.root = path;
  std::error_code ec;
  if (!fs::is_directory(d.root, ec))
    DataError(d.root, "no such folder (expected visp-rbt-apriltag)");
  const fs::path cam = d.root / "cam.json";
  std::ifstream cam_in(cam);
  if (!cam_in) DataError(cam, "missing (intrinsics)");
  nlohmann::json j;
  try {
    cam_in >> j;
    d.K.width = j.at("w").get<int>();
    d.K.height = j.at("h").get<int>();
    d.K.fx = j.at("px").get<double>();
    d.K.fy = j.at("py").get<double>();
    d.K.cx = j.at("u0").get<double>();
    d.K.cy = j.at("v0").get<double>();
    d.depth_scale_m = j.at("depthScale").get<double>();
    d.K.Validate();
  } catch (const std::exception& e) {
    DataError(cam, std::string("expected w, h, px, py, u0, v0, depthScale: ") + e.what());
  }
  const fs::path gt = d.root / "groundtruth.txt";
  std::ifstream gt_in(gt);
  if (!gt_in) DataError(gt, "missing (camera poses)");
  std::string line;
  int line_number = 0;
  while (std::getline(gt_in, line)) {
    ++line_number;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    int index = 0;
    double tx, ty, tz, qx, qy, qz, qw;
    if (!(s >> index >> tx >> ty >> tz >> qx >> qy >> qz >> qw)) {
      DataError(gt,
                "line " + std::to_string(line_number) + ": expected 'index tx ty tz qx qy qz qw'");
    }
    d.X_GC[index] = Pose(Eigen::Quaterniond(qw, qx, qy, qz), Eigen::Vector3d(tx, ty, tz));
  }
  if (d.X_GC.size() < 2) DataError(gt, "fewer than 2 poses");
  return d;
}

std::string FrameFile(const fs::path& root, const char* folder, int index) {
  char name[32];
  std::snprintf(name, sizeof(name), "%04d.png", index);
  return (root / folder / name).string();
}

camera::RgbdFrame LoadFrame(const Dataset& d, int index, double depth_factor) {
  camera::RgbdFrame f =
      LoadRgbdFrame(FrameFile(d.root, "rgb", index), "--data", FrameFile(d.root, "depth", index),
                    "--data", d.K, d.depth_scale_m);
  if (depth_factor != 1.0) f.depth_m *= depth_factor;
  return f;
}

struct PairSpec {
  int bottleneck = 0;  // Frame 0 of the pair (the reference).
  int live = 0;
};

// `count` pairs, the gaps cycled and the start frames spread evenly over the sequence.
std::vector<PairSpec> MakePairs(const Dataset& d, int count) {
  std::vector<int> frames;
  for (const auto& [index, pose] : d.X_GC) frames.push_back(index);
  std::vector<PairSpec> pairs;
  const int gaps = static_cast<int>(std::size(kFrameGaps));
  const int per_gap = (count + gaps - 1) / gaps;
  for (int p = 0; p < count; ++p) {
    const int gap = kFrameGaps[p % gaps];
    const int n = static_cast<int>(frames.size()) - gap;
    if (n <= 0) continue;
    const int j = p / gaps;
    const int start =
        per_gap > 1
            ? static_cast<int>(std::lround(static_cast<double>(j) * (n - 1) / (per_gap - 1)))
            : 0;
    pairs.push_back(
        {frames[static_cast<std::size_t>(start)], frames[static_cast<std::size_t>(start + gap)]});
  }
  return pairs;
}

struct Errors {
  std::vector<double> t_mm, r_deg, inliers;
  std::vector<double> cpu_ms;  // The estimate's thread CPU time: its cost on one idle core.
  int failures = 0;
  int n = 0;
};

void Add(Errors* e, bool ok, double t_mm, double r_deg, int inliers, double cpu_ms) {
  ++e->n;
  e->failures += !ok;
  e->t_mm.push_back(t_mm);
  e->r_deg.push_back(r_deg);
  e->inliers.push_back(inliers);
  e->cpu_ms.push_back(cpu_ms);
}

// "0.5 x, 500": the detection scale and the feature budget of a row.
std::string Resolution(const perception::FeatureOptions& features) {
  char text[64];
  std::snprintf(text, sizeof(text), "%g x, %d", features.downscale, features.max_features);
  return text;
}

void Run(const BenchRealdataArgs& args) {
  // Stage two's rows start from the config's servo.wrist, stage three's from servo.homography;
  // each row sets its detector (and RANSAC), --max-depth the depth range.
  const trial::TrialOptions effective = LoadConfigOrDefaults(args.config);
  const Dataset data = LoadDataset(args.data);
  std::optional<config::OutputDir> out;
  if (!args.out.empty()) out.emplace(args.out, args.force);
  std::vector<std::string> argv = {
      "odil", "bench", "realdata", "--data", args.data, "--pairs", std::to_string(args.pairs)};
  char number[64];
  std::snprintf(number, sizeof(number), "%g", args.max_depth_m);
  argv.insert(argv.end(), {"--max-depth", number});
  if (args.depth_factor != 1.0) {
    std::snprintf(number, sizeof(number), "%g", args.depth_factor);
    argv.insert(argv.end(), {"--depth-factor", number});
  }
  if (!args.out.empty()) {
    argv.insert(argv.end(), {"--out", args.out});
    if (args.force) argv.push_back("--force");
  }
  if (!args.config.empty()) argv.insert(argv.end(), {"--config", args.config});
  const std::string command = ShellJoin(argv);
  const std::string load_before = LoadAverage();
  const std::vector<PairSpec> pairs = MakePairs(data, args.pairs);
  std::printf("%s\n%zu pairs of %s\n\n", command.c_str(), pairs.size(), args.data.c_str());
  std::fflush(stdout);

  // Every row at the config's resolution and feature budget (the defaults: 0.5 x, 500), and
  // SIFT once more at full resolution with 2000 features: what precision the loop's budget buys
  // on real images (issue 22), beside what it costs.
  struct Row {
    std::string detector, label;
    bool ransac = false;
    bool full_resolution = false;
  };
  const std::vector<Row> rows = {
      {"sift", "SIFT+MNN/ratio", true},       {"sift", "SIFT+MNN/ratio", false},
      {"sift", "SIFT+MNN/ratio", true, true}, {"orb", "ORB+MNN/ratio", true},
      {"orb", "ORB+MNN/ratio", false},        {"akaze", "AKAZE+MNN/ratio", true},
      {"akaze", "AKAZE+MNN/ratio", false}};
  constexpr int kFullResolutionFeatures = 2000;
  auto row_options = [&](const Row& row) {
    perception::WristPoseEstimatorOptions options = effective.servo.wrist;
    options.features.type = row.detector;
    options.use_ransac = options.use_weights = row.ransac;
    options.max_depth_m = args.max_depth_m;
    if (row.full_resolution) {
      options.features.downscale = 1.0;
      options.features.max_features = kFullResolutionFeatures;
    }
    return options;
  };
  const std::vector<std::string> detectors = {"sift", "orb", "akaze"};
  std::vector<Errors> stage2(rows.size());
  std::map<std::string, Errors> stage3;
  std::vector<double> motion_t_mm, motion_r_deg;
  const auto t0 = std::chrono::steady_clock::now();

  // The scene is static and has no object mask: every pixel of frame 0 is "the object".
  const cv::Mat whole(data.K.height, data.K.width, CV_8UC1, cv::Scalar(255));
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const camera::RgbdFrame frame0 = LoadFrame(data, pairs[p].bottleneck, args.depth_factor);
    const camera::RgbdFrame frame1 = LoadFrame(data, pairs[p].live, args.depth_factor);
    // δ = X_C1C0 = X_GC1⁻¹ X_GC0 (p_C1 = δ p_C0), the estimators' convention (X_CwCwB).
    const Pose X_C1C0_true =
        data.X_GC.at(pairs[p].live).inverse() * data.X_GC.at(pairs[p].bottleneck);
    const RelativePoseError motion = ComputeRelativePoseError(Pose(), X_C1C0_true);
    motion_t_mm.push_back(10.0 * motion.translation_cm);
    motion_r_deg.push_back(motion.rotation_deg);
    for (std::size_t r = 0; r < rows.size(); ++r) {
      perception::WristPoseEstimator estimator(frame0, whole, row_options(rows[r]));
      const perception::WristEstimate e = estimator.Estimate(frame1);
      // A failure counts as the identity (no motion), as in bench matchers.
      const RelativePoseError err = ComputeRelativePoseError(e.X_CwCwB, X_C1C0_true);
      Add(&stage2[r], e.ok(), 10.0 * err.translation_cm, err.rotation_deg,
          e.ok() ? e.num_inliers : 0, e.timing.total_cpu_ms);
    }
    for (const std::string& detector : detectors) {
      // Without a config, the estimator's own defaults (the servo's differ only in rho_from_depth,
      // which the rotation measured here does not use).
      perception::HomographyEstimatorOptions options =
          args.config.empty() ? perception::HomographyEstimatorOptions{}
                              : effective.servo.homography;
      options.features.type = detector;
      options.max_depth_m = args.max_depth_m;
      perception::HomographyEstimator estimator(frame0, whole, options);
      const perception::HomographyEstimate h = estimator.Estimate(frame1);
      const Pose X_C1C0_rotation(
          h.ok() ? geometry::ExpSO3(h.theta_u) : Eigen::Quaterniond::Identity(),
          Eigen::Vector3d::Zero());
      const double r_deg = geometry::RotationDistance(X_C1C0_rotation, X_C1C0_true) * 180.0 / M_PI;
      Add(&stage3[detector], h.ok(), NAN, r_deg, h.ok() ? h.num_inliers : 0, h.timing.total_cpu_ms);
    }
    std::fprintf(stderr, "[bench realdata] pair %zu/%zu (frames %d-%d): %.0f s\n", p + 1,
                 pairs.size(), pairs[p].bottleneck, pairs[p].live,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }

  BenchTable table2("Stage two on real RGB-D pairs (visp-rbt-apriltag) vs AprilTag ground truth",
                    {{"method"},
                     {"RANSAC+weights"},
                     {"scale, features"},
                     {"pairs"},
                     {"fail", "%", 1},
                     {"t median", "mm", 2},
                     {"t p90", "mm", 2},
                     {"t max", "mm", 2},
                     {"r median", "deg", 2},
                     {"r p90", "deg", 2},
                     {"r max", "deg", 2},
                     {"median inliers"},
                     {"cpu median", "ms", 1},
                     {"cpu p99", "ms", 1}});
  table2.SetCommand(command);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const Errors& e = stage2[r];
    table2.AddRow({rows[r].label, std::string(rows[r].ransac ? "yes" : "no (paper)"),
                   Resolution(row_options(rows[r]).features), static_cast<std::int64_t>(e.n),
                   100.0 * e.failures / e.n, Percentile(e.t_mm, 50), Percentile(e.t_mm, 90),
                   Percentile(e.t_mm, 100), Percentile(e.r_deg, 50), Percentile(e.r_deg, 90),
                   Percentile(e.r_deg, 100),
                   static_cast<std::int64_t>(std::lround(Percentile(e.inliers, 50))),
                   Percentile(e.cpu_ms, 50), Percentile(e.cpu_ms, 99)});
  }
  BenchTable table3("Stage three (homography decomposition) rotation on the same pairs",
                    {{"method"},
                     {"pairs"},
                     {"fail", "%", 1},
                     {"r median", "deg", 2},
                     {"r p90", "deg", 2},
                     {"r max", "deg", 2},
                     {"median inliers"},
                     {"cpu median", "ms", 1},
                     {"cpu p99", "ms", 1}});
  table3.SetCommand(command);
  for (const std::string& detector : detectors) {
    const Errors& e = stage3[detector];
    table3.AddRow({detector + "+MNN/ratio+MAGSAC++", static_cast<std::int64_t>(e.n),
                   100.0 * e.failures / e.n, Percentile(e.r_deg, 50), Percentile(e.r_deg, 90),
                   Percentile(e.r_deg, 100),
                   static_cast<std::int64_t>(std::lround(Percentile(e.inliers, 50))),
                   Percentile(e.cpu_ms, 50), Percentile(e.cpu_ms, 99)});
  }
  char note[768];
  std::snprintf(note, sizeof(note),
                "%zu pairs (frame i, i+g), g cycling through 1, 5, 10, 20 and i spread over the "
                "sequence; true motion median %.1f mm / %.2f deg, max %.1f mm / %.2f deg. Frame "
                "i is the reference (bottleneck), mask = whole image (static scene), depth "
                "used up to %.2f m%s.",
                pairs.size(), Percentile(motion_t_mm, 50), Percentile(motion_r_deg, 50),
                Percentile(motion_t_mm, 100), Percentile(motion_r_deg, 100), args.max_depth_m,
                args.depth_factor != 1.0 ? " (depth multiplied by --depth-factor)" : "");
  const std::string cpu = CpuModel();
  const std::string machine = "Machine: " + (cpu.empty() ? std::string("unknown CPU") : cpu) +
                              "; load average before/after: " + load_before + " / " +
                              LoadAverage() + ".";
  for (BenchTable* t : {&table2, &table3}) {
    t->AddNote(note);
    t->AddNote(
        "Errors: t = |t_est - t_true| of X_C1C0 (mm), r = angle of R_est R_true^-1 (deg). A "
        "failed estimate counts as the identity (error = the true motion) in the distribution "
        "and in 'fail'.");
    t->AddNote(
        "cpu: the estimate's thread CPU time with one library thread, i.e. its cost on one "
        "idle core (the bottleneck's features, extracted once, not counted); wall time on a "
        "shared machine is longer. Reported, never used for a decision.");
    t->AddNote(
        "Caveats: depth reads ~2% farther than the tag board implies (data README), which "
        "scales stage two's translation by ~1.02 (rotation unaffected; --depth-factor 0.98 "
        "undoes it); the AprilTag ground truth is itself uncertain: on some pairs SIFT and "
        "AKAZE agree with each other to a few mm but not with the tags (docs/bench-matchers.md), "
        "so these errors are upper bounds.");
    t->AddNote(machine);
    t->SetMeta("pairs", args.pairs);
    t->SetMeta("max_depth_m", args.max_depth_m);
    t->SetMeta("depth_factor", args.depth_factor);
    t->SetMeta("cpu", cpu);
  }
  nlohmann::json pair_list = nlohmann::json::array();
  for (const PairSpec& p : pairs) pair_list.push_back({p.bottleneck, p.live});
  table2.SetMeta("pair_frames", pair_list);
  std::fputs(table2.ToMarkdown().c_str(), stdout);
  std::fputs("\n", stdout);
  std::fputs(table3.ToMarkdown().c_str(), stdout);
  if (out) {
    WriteBenchResults({table2, table3}, *out);
    WriteConfigYaml(*out, effective);
    out->Commit();
    std::printf("\nwrote %s\n", out->target().c_str());
  }
}

}  // namespace

void RegisterBenchRealdata(CLI::App& bench) {
  auto args = std::make_shared<BenchRealdataArgs>();
  CLI::App* cmd = bench.add_subcommand(
      "realdata",
      "Stage-two (and stage-three rotation) errors on real RGB-D pairs of visp-rbt-apriltag");
  cmd->add_option("--data", args->data, "The visp-rbt-apriltag folder (cam.json, rgb/, depth/)")
      ->required();
  cmd->add_option("--pairs", args->pairs, "Number of frame pairs")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  cmd->add_option("--max-depth", args->max_depth_m,
                  "Depth used up to this (m): the hand-held camera is ~0.5-1.2 m from the scene")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--depth-factor", args->depth_factor,
                  "Multiply every depth by this (0.98 undoes the data's ~2% far bias)")
      ->check(CLI::Range(0.5, 2.0))
      ->capture_default_str();
  cmd->add_option("--out", args->out, "Write results.md and results.json into this folder");
  cmd->add_flag("--force", args->force, "Replace a non-empty --out folder");
  AddConfigOption(*cmd, &args->config)
      ->description(
          "YAML configuration (docs/config.md): servo.wrist and servo.homography are "
          "the rows' starting points (each row sets its detector and RANSAC); "
          "written to OUT/config.yaml");
  cmd->callback([args] { Run(*args); });
}

}  // namespace odil::app
