// libFuzzer target for scene and object files (docs/scenes.md): sim::LoadScene, sim::LoadObject
// and the MJCF fragment check sim::CheckMjcfFragment (src/sim/scene.cc, mjcf_fragment.cc). Run
// it with scripts/fuzz.sh; findings and what a user gets for each bad input are in
// docs/bad-inputs.md.
//
// How the bytes become files. A scene names object files, and an object names its MJCF fragment,
// so the input is split into files of a per-process temporary folder (mkdtemp under $TMPDIR,
// removed at exit):
//
//   <scene.yaml text>
//   #@file objects/thing.yaml
//   <an object description>
//   #@file objects/thing.xml
//   <its MJCF fragment>
//
// Everything before the first line that starts with "#@file " is scene.yaml. Each "#@file NAME"
// line starts a section holding the file NAME (a relative path of letters, digits, '_', '-' and
// '.', at most three parts, no "..", at most eight sections; other names are ignored) up to the
// next such line or the end. The folder then holds these files and nothing else. An object file the
// scene names that no section provides resolves as in any scene: beside scene.yaml, then in the
// assets (objects/mug.yaml is the built-in mug), so the built-in scene parses as a seed as is.
//
// The property checked: LoadScene of scene.yaml, LoadObject of every section named *.yaml, and
// CheckMjcfFragment of every section named *.xml either succeed or throw config::ConfigError
// (CheckMjcfFragment returns its problem, it never throws); any other exception, a crash, a
// sanitizer report, a leak or a hang is a finding. What loads must keep the loaders' promises:
// every object's fragment passes the fragment check, and every texture is 8 to 2048 pixels.

#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <string>
#include <typeinfo>
#include <vector>

#include "fuzz_support.h"
#include "odil/config/yaml_node.h"
#include "odil/sim/mjcf_fragment.h"
#include "odil/sim/scene.h"

namespace {

namespace fs = std::filesystem;

constexpr char kTarget[] = "fuzz_scene_loader";
constexpr std::size_t kMaxSections = 8;

struct State {
  fs::path root;
  std::map<fs::path, std::string> on_disk;  // The files the folder holds now, and their bytes.
};
State* g_state = nullptr;

using odil::fuzz::Verbose;

[[noreturn]] void Finding(const std::string& what) { odil::fuzz::Finding(kTarget, what); }

// A section name the harness writes: short, plain characters, inside the folder.
bool AcceptedName(const std::string& name) {
  if (name.empty() || name.size() > 100 || name.front() == '/') return false;
  int parts = 1;
  for (char c : name) {
    const bool plain = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                       c == '_' || c == '-' || c == '.' || c == '/';
    if (!plain) return false;
    if (c == '/') ++parts;
  }
  if (parts > 3) return false;
  for (const fs::path& part : fs::path(name)) {
    if (part == ".." || part == "." || part.empty()) return false;
  }
  return name != "scene.yaml";
}

// The sections the harness writes (the header comment): accepted names, the first kMaxSections.
std::map<std::string, std::string> AcceptedSections(const std::map<std::string, std::string>& all) {
  std::map<std::string, std::string> accepted;
  for (const auto& [name, bytes] : all) {
    if (AcceptedName(name) && accepted.size() < kMaxSections) accepted[name] = bytes;
  }
  return accepted;
}

// Makes the folder hold exactly `files` (relative name -> bytes): files of the previous input
// that this one lacks are removed, with the folders only they needed, and only files whose bytes
// differ are written, since file-system calls are most of a run's time. A folder that no wanted
// file needs is removed, so the folder's state depends on this input alone.
void Materialise(const std::map<std::string, std::string>& files) {
  std::error_code ec;
  std::set<fs::path> wanted_folders;
  for (const auto& [name, bytes] : files) {
    for (fs::path p = fs::path(name).parent_path(); !p.empty(); p = p.parent_path()) {
      wanted_folders.insert(g_state->root / p);
    }
  }
  for (auto it = g_state->on_disk.begin(); it != g_state->on_disk.end();) {
    const std::string name = fs::relative(it->first, g_state->root, ec).string();
    if (files.count(name) == 0) {
      fs::remove(it->first, ec);
      it = g_state->on_disk.erase(it);
    } else {
      ++it;
    }
  }
  std::vector<fs::path> folders;
  for (const fs::directory_entry& entry : fs::recursive_directory_iterator(g_state->root, ec)) {
    if (entry.is_directory(ec)) folders.push_back(entry.path());
  }
  for (auto it = folders.rbegin(); it != folders.rend(); ++it) {  // Deepest first.
    if (wanted_folders.count(*it) == 0) fs::remove_all(*it, ec);
  }
  for (auto it = g_state->on_disk.begin(); it != g_state->on_disk.end();) {
    it = fs::exists(it->first, ec) ? std::next(it) : g_state->on_disk.erase(it);
  }
  for (const auto& [name, bytes] : files) {
    const fs::path path = g_state->root / name;
    const auto current = g_state->on_disk.find(path);
    if (current != g_state->on_disk.end() && current->second == bytes) continue;
    fs::create_directories(path.parent_path(), ec);
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    // A name may be taken by a folder another section needs ("objects" and "objects/x.yaml"):
    // then that file is simply absent, as it would be for a user.
    if (out) {
      g_state->on_disk[path] = bytes;
    } else {
      g_state->on_disk.erase(path);
    }
  }
}

void CheckKept(const odil::sim::ObjectDescription& object, const std::string& what) {
  const std::string problem = odil::sim::CheckMjcfFragment(object.mjcf_fragment);
  if (!problem.empty()) Finding(what + " loaded with a fragment the check refuses: " + problem);
  for (const odil::sim::MaterialSpec& m : object.materials) {
    if (m.texture.width_px < 8 || m.texture.width_px > 2048) {
      Finding(what + " loaded with a texture of " + std::to_string(m.texture.width_px) + " px");
    }
  }
}

// Runs `load`; a ConfigError is a refusal, any other exception a finding.
template <typename Load>
void Attempt(const std::string& what, Load load) {
  try {
    load();
    if (Verbose()) std::fprintf(stderr, "fuzz_scene_loader: %s loaded\n", what.c_str());
  } catch (const odil::config::ConfigError& e) {
    if (Verbose())
      std::fprintf(stderr, "fuzz_scene_loader: %s refused: %s\n", what.c_str(), e.what());
  } catch (const std::exception& e) {
    Finding(what + " threw " + typeid(e).name() + " instead of config::ConfigError: " + e.what());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (g_state == nullptr) g_state = new State{odil::fuzz::TempFolder(kTarget), {}};
  std::map<std::string, std::string> all_sections;
  const std::string scene_text = odil::fuzz::SplitSections(
      std::string(reinterpret_cast<const char*>(data), size), &all_sections);
  const std::map<std::string, std::string> sections = AcceptedSections(all_sections);
  std::map<std::string, std::string> files = sections;
  files["scene.yaml"] = scene_text;
  Materialise(files);
  const fs::path scene_path = g_state->root / "scene.yaml";

  Attempt("scene.yaml", [&] {
    const odil::sim::SceneDescription scene = odil::sim::LoadScene(scene_path.string());
    for (const odil::sim::ObjectInstance& instance : scene.objects) {
      CheckKept(instance.object, "scene object '" + instance.name + "'");
    }
    if (scene.table_material.texture.width_px < 8 || scene.table_material.texture.width_px > 2048) {
      Finding("a table texture of " + std::to_string(scene.table_material.texture.width_px) +
              " px");
    }
  });
  for (const auto& [name, bytes] : sections) {
    const std::string extension = fs::path(name).extension().string();
    if (extension == ".yaml") {
      Attempt(name, [&, &section_name = name] {
        CheckKept(odil::sim::LoadObject((g_state->root / section_name).string()), section_name);
      });
    } else if (extension == ".xml") {
      try {
        const std::string problem = odil::sim::CheckMjcfFragment(bytes);
        if (Verbose()) {
          std::fprintf(stderr, "fuzz_scene_loader: %s: %s\n", name.c_str(),
                       problem.empty() ? "fragment accepted" : problem.c_str());
        }
      } catch (const std::exception& e) {
        Finding("CheckMjcfFragment threw " + std::string(typeid(e).name()) + ": " + e.what());
      }
    }
  }
  return 0;
}
