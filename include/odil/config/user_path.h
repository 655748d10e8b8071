#pragma once
// Paths a user wrote (a task's scene.base, an object's mjcf, a --demo folder) looked at without
// throwing. std::filesystem's throwing overloads turn a name that is too long, a loop of links
// or a folder without permission into std::filesystem::filesystem_error, an error that names
// neither the file the path came from nor its key; every check here returns or throws
// ConfigError instead, with the path and what it is.

#include <filesystem>
#include <string>

namespace odil::config {

enum class PathKind {
  kMissing,  ///< Nothing at the path (or a dangling link).
  kRegularFile,
  kDirectory,
  kOther,       ///< A device, FIFO or socket.
  kUnreadable,  ///< The system could not tell (name too long, link loop, permission, ...).
};

struct PathStatus {
  PathKind kind = PathKind::kMissing;
  std::string error;  ///< The system's words, for kUnreadable.
};

/// What is at `path` (links followed). Never throws.
PathStatus InspectPath(const std::filesystem::path& path);

/// True if something (a file, folder, ...) is at `path`. Never throws: an unreadable path is
/// false.
bool PathExists(const std::filesystem::path& path);

/// "is a folder", "does not exist", "is not a regular file (a device, FIFO or socket)",
/// "cannot be inspected: File name too long", or "" for a regular file.
std::string RegularFileProblem(const std::filesystem::path& path);

/// The user's text for a message: cut after 200 characters (with the full length said).
std::string ShownText(const std::string& text);

/// "" if `text` is valid UTF-8 (no overlong forms, surrogates or code points beyond U+10FFFF);
/// else where it is not, e.g. "byte 0xff at offset 1 is not UTF-8". YAML streams are Unicode:
/// yaml-cpp passes other bytes through, and its emitter then writes them as escapes that read
/// back as other characters (a demo's camera name changed in a save and reload).
std::string Utf8Problem(const std::string& text);

/// Throws ConfigError "<what> '<path>' <problem>" unless `path` is a regular file.
void RequireRegularFile(const std::filesystem::path& path, const std::string& what);

}  // namespace odil::config
