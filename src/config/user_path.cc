#include "odil/config/user_path.h"

#include "odil/config/yaml_node.h"

namespace odil::config {

namespace fs = std::filesystem;

PathStatus InspectPath(const fs::path& path) {
  PathStatus s;
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (ec && status.type() != fs::file_type::not_found) {
    s.kind = PathKind::kUnreadable;
    s.error = ec.message();
    return s;
  }
  switch (status.type()) {
    case fs::file_type::not_found:
    case fs::file_type::none:
      s.kind = PathKind::kMissing;
      break;
    case fs::file_type::regular:
      s.kind = PathKind::kRegularFile;
      break;
    case fs::file_type::directory:
      s.kind = PathKind::kDirectory;
      break;
    default:
      s.kind = PathKind::kOther;
      break;
  }
  return s;
}

bool PathExists(const fs::path& path) {
  const PathKind kind = InspectPath(path).kind;
  return kind != PathKind::kMissing && kind != PathKind::kUnreadable;
}

std::string RegularFileProblem(const fs::path& path) {
  const PathStatus s = InspectPath(path);
  switch (s.kind) {
    case PathKind::kRegularFile:
      return "";
    case PathKind::kMissing:
      return "does not exist";
    case PathKind::kDirectory:
      return "is a folder, not a file";
    case PathKind::kOther:
      return "is not a regular file (a device, FIFO or socket)";
    case PathKind::kUnreadable:
      return "cannot be inspected: " + s.error;
  }
  return "is not a regular file";
}

std::string ShownText(const std::string& text) {
  constexpr std::size_t kMaxShown = 200;
  if (text.size() <= kMaxShown) return text;
  return text.substr(0, kMaxShown) + "... (" + std::to_string(text.size()) + " characters)";
}

void RequireRegularFile(const fs::path& path, const std::string& what) {
  const std::string problem = RegularFileProblem(path);
  if (!problem.empty()) throw ConfigError(what + " '" + ShownText(path.string()) + "' " + problem);
}

}  // namespace odil::config
