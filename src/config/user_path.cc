#include "odil/config/user_path.h"

#include <cstdint>
#include <cstdio>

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

std::string Utf8Problem(const std::string& text) {
  const auto byte_at = [&](std::size_t i) { return static_cast<unsigned char>(text[i]); };
  const auto bad = [&](std::size_t i) {
    char hex[8];
    std::snprintf(hex, sizeof(hex), "0x%02x", byte_at(i));
    return "byte " + std::string(hex) + " at offset " + std::to_string(i) + " is not UTF-8";
  };
  for (std::size_t i = 0; i < text.size();) {
    const unsigned char c = byte_at(i);
    if (c < 0x80) {
      ++i;
      continue;
    }
    // Lead byte: sequence length and the smallest code point it may encode (no overlongs).
    std::size_t length = 0;
    std::uint32_t code = 0, min_code = 0;
    if (c >= 0xC2 && c <= 0xDF) {
      length = 2, code = c & 0x1Fu, min_code = 0x80;
    } else if (c >= 0xE0 && c <= 0xEF) {
      length = 3, code = c & 0x0Fu, min_code = 0x800;
    } else if (c >= 0xF0 && c <= 0xF4) {
      length = 4, code = c & 0x07u, min_code = 0x10000;
    } else {
      return bad(i);
    }
    if (i + length > text.size()) return bad(i);
    for (std::size_t k = 1; k < length; ++k) {
      if ((byte_at(i + k) & 0xC0u) != 0x80u) return bad(i + k);
      code = (code << 6) | (byte_at(i + k) & 0x3Fu);
    }
    if (code < min_code || code > 0x10FFFF || (code >= 0xD800 && code <= 0xDFFF)) return bad(i);
    i += length;
  }
  return "";
}

void RequireRegularFile(const fs::path& path, const std::string& what) {
  const std::string problem = RegularFileProblem(path);
  if (!problem.empty()) throw ConfigError(what + " '" + ShownText(path.string()) + "' " + problem);
}

}  // namespace odil::config
