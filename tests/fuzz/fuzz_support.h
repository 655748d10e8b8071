#pragma once
// What the fuzz harnesses share (tests/fuzz/*.cc): reporting a finding, a per-process temporary
// folder, and the "#@file NAME" sections by which one input carries several files.

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

namespace odil::fuzz {

/// Prints "<target>: <what>" and aborts, which libFuzzer records as a crash with its input (and
/// which fails the replay test fuzz.replay.<target>).
[[noreturn]] inline void Finding(const char* target, const std::string& what) {
  std::fprintf(stderr, "%s: %s\n", target, what.c_str());
  std::abort();
}

/// ODIL_FUZZ_VERBOSE=1: the harness prints each input's outcome.
inline bool Verbose() {
  static const bool verbose = std::getenv("ODIL_FUZZ_VERBOSE") != nullptr;
  return verbose;
}

/// A folder of this process's own under $TMPDIR (mkdtemp), made on first use and removed at exit
/// (scripts/fuzz.sh also removes $TMPDIR after a crash).
inline const std::filesystem::path& TempFolder(const char* target) {
  static std::filesystem::path* folder = nullptr;
  if (folder == nullptr) {
    std::string pattern =
        (std::filesystem::temp_directory_path() / (std::string(target) + "_XXXXXX")).string();
    if (mkdtemp(pattern.data()) == nullptr) Finding(target, "mkdtemp failed for " + pattern);
    folder = new std::filesystem::path(pattern);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(*folder, ec);
    });
  }
  return *folder;
}

/// Writes `bytes` to `path` as they are; a failure is the harness's own, a finding.
inline void WriteBytes(const char* target, const std::filesystem::path& path,
                       const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) Finding(target, "cannot write " + path.string());
}

/// Splits an input that carries several files:
///
///   <main file's text>
///   #@file NAME
///   <the bytes of file NAME>
///   ...
///
/// Returns everything before the first line that starts with "#@file " (a comment in YAML, so a
/// plain YAML file is an input as it is); each marker line starts a section holding the bytes up
/// to the next marker line or the end. A repeated NAME keeps its last section. Which names a
/// harness accepts is its own business.
inline std::string SplitSections(const std::string& input,
                                 std::map<std::string, std::string>* sections) {
  static constexpr char kMarker[] = "#@file ";
  auto next_marker = [&](std::size_t from) {
    for (std::size_t at = input.find(kMarker, from); at != std::string::npos;
         at = input.find(kMarker, at + 1)) {
      if (at == 0 || input[at - 1] == '\n') return at;
    }
    return std::string::npos;
  };
  std::size_t at = next_marker(0);
  const std::string main_text = input.substr(0, at);
  while (at != std::string::npos) {
    const std::size_t name_begin = at + sizeof(kMarker) - 1;
    const std::size_t line_end = input.find('\n', name_begin);
    const std::string name = input.substr(
        name_begin, line_end == std::string::npos ? std::string::npos : line_end - name_begin);
    const std::size_t content_begin = line_end == std::string::npos ? input.size() : line_end + 1;
    at = next_marker(content_begin);
    (*sections)[name] = input.substr(
        content_begin, at == std::string::npos ? std::string::npos : at - content_begin);
  }
  return main_text;
}

}  // namespace odil::fuzz
