#pragma once
// What one test trial leaves on disk, shared by `odil run` (one trial) and `odil bench tasks`
// (hundreds): result.json (docs/cli.md "result.json"), steps.csv, key frames, report.html and
// config.yaml (the effective configuration, docs/config.md: `odil run --config` re-runs it).

#include <nlohmann/json.hpp>

#include <filesystem>
#include <functional>
#include <string>

#include "odil/demo/demonstration.h"
#include "odil/report/html_report.h"
#include "odil/trial/trial.h"

namespace odil::app {

/// A line of progress ("no video: ..."); may be empty.
using ProgressFn = std::function<void(const std::string&)>;

/// result.json's content: format "odil.run", version 1. `complete` is false for an interrupted
/// trial, so that a reader never takes partial results for a finished run.
nlohmann::json TrialResultToJson(const trial::TrialResult& result, const std::string& demo_path,
                                 bool complete);

struct RunFolderOptions {
  std::string demo_path;  ///< Recorded in result.json and the report.
  bool key_frame_pngs = true;    ///< bottleneck_*.png and the result's key frames as PNG files.
  bool video = false;            ///< run.mp4 from result.video (needs TrialOptions::keep_frames).
  bool frame_pngs = false;       ///< frames/NNNN.png: the video's frames (needs keep_frames).
  int report_image_width_px = 960;  ///< Report images are JPEG, downscaled to this width.
  /// Extra links in the report (e.g. back to a benchmark's index), relative to the folder.
  std::vector<report::Link> links;
  /// The trial's effective configuration (trial::DumpTrialConfig), written as config.yaml
  /// beside result.json so that the run can be repeated exactly; nothing if empty.
  std::string config_yaml;
};

/// Writes result.json, steps.csv, report.html, config.yaml (and PNGs, video as asked) into `dir`,
/// which must exist. Throws std::runtime_error naming a file that cannot be written.
void WriteRunFolder(const std::filesystem::path& dir, const demo::Demonstration& demo,
                    const trial::TrialResult& result, const RunFolderOptions& options,
                    const ProgressFn& progress = nullptr);

/// Writes `j` (indented) to `path` through a temporary file and a rename.
void WriteJsonFile(const std::filesystem::path& path, const nlohmann::json& j);

}  // namespace odil::app
