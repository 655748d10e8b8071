// libFuzzer target for the demo loader, odil::demo::LoadDemonstration (src/demo/demonstration.cc;
// the folder format is docs/demo-format.md). Run it with scripts/fuzz.sh; findings and what a
// user gets for each bad input are in docs/bad-inputs.md.
//
// How the bytes become a demo folder. A demo is a folder (demo.yaml, six PNGs, trajectory.csv),
// so the input is split into files:
//
//   <demo.yaml text>
//   #@file trajectory.csv
//   <the CSV's bytes>
//   #@file wrist_mask.png
//   <the PNG's bytes>
//   ...
//
// Everything before the first line that starts with "#@file " is demo.yaml. Each "#@file NAME"
// line starts a section that replaces the companion file NAME (one of trajectory.csv and
// {global,wrist}_{rgb,depth,mask}.png; other names are ignored) with the bytes up to the next
// such line or the end. The marker is a YAML comment, so a plain demo.yaml is an input as is.
// Companions without a section are fixed valid files: a small demo (8 x 6 px images for both
// cameras, a 3-sample trajectory) written once by SaveDemonstration at start-up. A demo.yaml with
// `intrinsics: {width: 8, height: 6, ...}` therefore loads completely (the seed corpus has such
// files, tests/fuzz/corpus/fuzz_demo_loader/).
//
// The property checked: LoadDemonstration either returns a demo or throws config::ConfigError;
// any other exception, a crash, a sanitizer report, a leak or a hang is a finding. A demo that
// loads must also save (SaveDemonstration) and load again with the same names, so the writer is
// exercised on whatever the loader accepts.
//
// Files live in a per-process temporary folder (mkdtemp under $TMPDIR), removed at exit. With
// ODIL_FUZZ_VERBOSE=1 the harness prints each input's outcome (the ConfigError's message), e.g.
// `ODIL_FUZZ_VERBOSE=1 build-fuzz/tests/fuzz/fuzz_demo_loader
// tests/fuzz/corpus/fuzz_demo_loader/*`.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <typeinfo>

#include "fuzz_support.h"
#include "odil/camera/rgbd_frame.h"
#include "odil/config/yaml_node.h"
#include "odil/demo/demonstration.h"

namespace {

namespace fs = std::filesystem;
using odil::demo::Demonstration;

constexpr char kTarget[] = "fuzz_demo_loader";
constexpr int kWidthPx = 8;
constexpr int kHeightPx = 6;

// The folder the fuzzer loads from, a folder of the valid companions, and the companions' bytes.
struct State {
  fs::path root;
  fs::path demo_dir;
  fs::path resave_dir;
  std::map<std::string, std::string> companions;  // name -> valid default bytes
  std::map<std::string, std::string> on_disk;     // name -> bytes now in demo_dir
};
State* g_state = nullptr;

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

void WriteBytes(const fs::path& path, const std::string& bytes) {
  odil::fuzz::WriteBytes(kTarget, path, bytes);
}

using odil::fuzz::Verbose;

[[noreturn]] void Finding(const std::string& what) { odil::fuzz::Finding(kTarget, what); }

// A valid act-act demo with tiny images: the companions of every input.
Demonstration CompanionDemo() {
  Demonstration demo;
  demo.task = "fuzz";
  demo.created_by = "fuzz_demo_loader";
  const odil::camera::Intrinsics K = odil::camera::Intrinsics::FromFovY(kWidthPx, kHeightPx, 1.0);
  for (odil::demo::BottleneckView* view : {&demo.global, &demo.wrist}) {
    view->camera = view == &demo.global ? "global" : "wrist";
    view->frame = odil::camera::MakeFrame(K, 0.0);
    view->frame.rgb.setTo(cv::Scalar(10, 20, 30));
    view->frame.depth_m.setTo(0.5);
    view->frame.depth_m.at<float>(0, 0) = 0.0f;  // One invalid pixel.
    view->mask = cv::Mat::zeros(kHeightPx, kWidthPx, CV_8UC1);
    view->mask(cv::Rect(2, 2, 3, 2)).setTo(255);
  }
  for (int i = 0; i < 3; ++i) {
    demo.trajectory.t_s.push_back(0.1 * i);
    for (int a = 0; a < odil::robot::kNumArms; ++a) {
      demo.trajectory.q_rad[a].push_back(odil::robot::ArmJoints::Constant(0.01 * i));
      demo.trajectory.gripper_opening_m[a].push_back(0.02);
      demo.trajectory.gripper_force_n[a].push_back(15.0);
    }
  }
  demo.plan.paradigm = odil::coordination::Paradigm::kActAct;
  demo.plan.servo_arm = demo.servo_arm;
  for (auto& primitives : demo.plan.primitives) {
    odil::coordination::Primitive act;
    act.kind = odil::coordination::PrimitiveKind::kAct;
    act.t_begin_s = 0.0;
    act.t_end_s = 0.2;
    primitives.push_back(act);
  }
  return demo;
}

void Setup() {
  g_state = new State;
  g_state->root = odil::fuzz::TempFolder(kTarget);
  const fs::path companion_dir = g_state->root / "companions";
  odil::demo::SaveDemonstration(CompanionDemo(), companion_dir, false);
  for (const char* name :
       {"trajectory.csv", "global_rgb.png", "global_depth.png", "global_mask.png", "wrist_rgb.png",
        "wrist_depth.png", "wrist_mask.png"}) {
    g_state->companions[name] = ReadBytes(companion_dir / name);
  }
  g_state->demo_dir = g_state->root / "demo";
  g_state->resave_dir = g_state->root / "resaved";
  fs::create_directories(g_state->demo_dir);
}

void CheckSavesAndReloads(const Demonstration& demo) {
  Demonstration reloaded;
  try {
    odil::demo::SaveDemonstration(demo, g_state->resave_dir, true);
    reloaded = odil::demo::LoadDemonstration(g_state->resave_dir);
  } catch (const std::exception& e) {
    Finding(std::string("a demo that loads does not save and load again: ") + e.what());
  }
  if (reloaded.task != demo.task || reloaded.created_by != demo.created_by ||
      reloaded.global.camera != demo.global.camera || reloaded.wrist.camera != demo.wrist.camera) {
    Finding("save + load changed a name: task '" + demo.task + "' -> '" + reloaded.task + "'");
  }
  for (int a = 0; a < odil::robot::kNumArms; ++a) {
    for (size_t i = 0; i < demo.plan.primitives[a].size(); ++i) {
      if (reloaded.plan.primitives[a][i].object != demo.plan.primitives[a][i].object) {
        Finding("save + load changed a primitive's object '" + demo.plan.primitives[a][i].object +
                "'");
      }
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (g_state == nullptr) Setup();
  std::map<std::string, std::string> sections;
  const std::string yaml =
      odil::fuzz::SplitSections(std::string(reinterpret_cast<const char*>(data), size), &sections);
  for (const auto& [name, bytes] : g_state->companions) {
    const auto section = sections.find(name);
    const std::string& wanted = section == sections.end() ? bytes : section->second;
    auto [current, inserted] = g_state->on_disk.try_emplace(name);
    if (inserted || current->second != wanted) {
      WriteBytes(g_state->demo_dir / name, wanted);
      current->second = wanted;
    }
  }
  WriteBytes(g_state->demo_dir / "demo.yaml", yaml);

  Demonstration demo;
  try {
    demo = odil::demo::LoadDemonstration(g_state->demo_dir);
  } catch (const odil::config::ConfigError& e) {
    if (Verbose()) std::fprintf(stderr, "fuzz_demo_loader: refused: %s\n", e.what());
    return 0;  // The expected way to refuse a bad demo.
  } catch (const std::exception& e) {
    Finding(std::string("LoadDemonstration threw ") + typeid(e).name() +
            " instead of config::ConfigError: " + e.what());
  }
  CheckSavesAndReloads(demo);
  if (Verbose()) std::fprintf(stderr, "fuzz_demo_loader: loaded, saved and loaded again\n");
  return 0;
}
