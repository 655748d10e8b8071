// libFuzzer target for trajectory.csv on its own, demo::ReadTrajectoryCsv
// (src/demo/trajectory_csv.cc; the format is docs/demo-format.md). Run it with scripts/fuzz.sh;
// findings and what a user gets for each bad input are in docs/bad-inputs.md.
//
// The input is the bytes of one trajectory.csv, written to a per-process temporary folder
// (mkdtemp under $TMPDIR, removed at exit).
//
// The property checked: ReadTrajectoryCsv either returns a trajectory or throws
// config::ConfigError; any other exception, a crash, a sanitizer report, a leak or a hang is a
// finding. A trajectory that loads must be one the robot could follow as the reader promises
// (at least two samples, strictly increasing finite times, finite values), and must survive
// WriteTrajectoryCsv + ReadTrajectoryCsv bit for bit.

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>
#include <typeinfo>

#include "fuzz_support.h"
#include "odil/config/yaml_node.h"
#include "odil/demo/trajectory_csv.h"

namespace {

namespace fs = std::filesystem;
using odil::coordination::JointTrajectory;

constexpr char kTarget[] = "fuzz_trajectory_csv";

[[noreturn]] void Finding(const std::string& what) { odil::fuzz::Finding(kTarget, what); }

bool AllFinite(const JointTrajectory& t) {
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(t.t_s[i])) return false;
    for (int a = 0; a < odil::robot::kNumArms; ++a) {
      if (!t.q_rad[a][i].allFinite() || !std::isfinite(t.gripper_opening_m[a][i]) ||
          !std::isfinite(t.gripper_force_n[a][i])) {
        return false;
      }
    }
  }
  return true;
}

bool Identical(const JointTrajectory& x, const JointTrajectory& y) {
  if (x.t_s != y.t_s) return false;
  for (int a = 0; a < odil::robot::kNumArms; ++a) {
    if (x.q_rad[a] != y.q_rad[a] || x.gripper_opening_m[a] != y.gripper_opening_m[a] ||
        x.gripper_force_n[a] != y.gripper_force_n[a]) {
      return false;
    }
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const bool verbose = odil::fuzz::Verbose();
  const fs::path& dir = odil::fuzz::TempFolder(kTarget);
  const fs::path path = dir / "trajectory.csv", copy = dir / "copy.csv";
  odil::fuzz::WriteBytes(kTarget, path, std::string(reinterpret_cast<const char*>(data), size));
  JointTrajectory trajectory;
  try {
    trajectory = odil::demo::ReadTrajectoryCsv(path);
  } catch (const odil::config::ConfigError& e) {
    if (verbose) std::fprintf(stderr, "fuzz_trajectory_csv: refused: %s\n", e.what());
    return 0;  // The expected way to refuse a bad file.
  } catch (const std::exception& e) {
    Finding(std::string("ReadTrajectoryCsv threw ") + typeid(e).name() +
            " instead of config::ConfigError: " + e.what());
  }
  if (trajectory.size() < 2) Finding("a trajectory of fewer than 2 samples loaded");
  if (!AllFinite(trajectory)) Finding("a trajectory with a non-finite value loaded");
  for (std::size_t i = 1; i < trajectory.size(); ++i) {
    if (!(trajectory.t_s[i] > trajectory.t_s[i - 1])) Finding("times do not increase");
  }
  try {
    odil::demo::WriteTrajectoryCsv(copy, trajectory);
    if (!Identical(odil::demo::ReadTrajectoryCsv(copy), trajectory)) {
      Finding("write + read changed the trajectory");
    }
  } catch (const std::exception& e) {
    Finding(std::string("a trajectory that loads does not write and load again: ") + e.what());
  }
  if (verbose) std::fprintf(stderr, "fuzz_trajectory_csv: loaded %zu samples\n", trajectory.size());
  return 0;
}
