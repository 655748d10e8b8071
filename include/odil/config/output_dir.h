#pragma once
// Output folders that never lose a user's data and never look complete when they are not:
// results are written into a hidden staging folder beside the target and moved into place only
// when the command succeeds (docs/design.md, "Safe failure"). Two more rules keep a user's data:
//   - `--force` never replaces a folder that holds, or lies inside, one of the command's own
//     inputs (`odil run --demo D --out D --force` would have deleted the demo it read);
//   - one command at a time per output folder: the folder is locked (flock on a hidden
//     `.<name>.lock` beside it) from construction until the OutputDir is destroyed, and a
//     second command is refused naming the first one's process.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace odil::config {

/// Why `folder` may not be replaced or emptied by a command reading `inputs`: "holds this
/// command's input X" or "lies inside this command's input X" for the first input it overlaps
/// (links and `..` resolved as far as they exist), or "" if it overlaps none.
std::string InputOverlap(const std::filesystem::path& folder,
                         const std::vector<std::filesystem::path>& inputs);

/// One command at a time per output folder: an exclusive flock on `.<name>.lock` beside
/// `folder`, holding the process id, taken on construction (a second command is refused with a
/// ConfigError naming the first one's process) and released and removed on destruction. The
/// folder itself need not exist.
class FolderLock {
 public:
  /// `shown`: the path as the user gave it, for messages.
  FolderLock(const std::filesystem::path& folder, const std::filesystem::path& shown);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  std::filesystem::path path_;
  int fd_ = -1;
};

class OutputDir {
 public:
  /// Checks that `target` can be written: it must not exist, or be an empty folder, or
  /// `force` must be set (then it is replaced on Commit). Creates the staging folder. Throws
  /// ConfigError with a one-line message naming the path otherwise (exists and not empty,
  /// not a folder, parent not writable).
  /// `inputs`: files and folders the command reads (demo, recording, config, task file); a
  /// target that equals one, holds one or lies inside one is refused when it exists and is not
  /// empty, with or without `force`.
  OutputDir(const std::filesystem::path& target, bool force,
            const std::vector<std::filesystem::path>& inputs = {});
  /// Removes the staging folder if Commit() was not called (the target is left untouched).
  ~OutputDir();
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;

  /// Where to write files now.
  const std::filesystem::path& staging() const { return staging_; }
  std::string Path(const std::string& file_name) const { return (staging_ / file_name).string(); }
  const std::filesystem::path& target() const { return target_; }

  /// Moves the staging folder to the target (replacing it if `force`). Throws ConfigError on
  /// failure, leaving the staging folder in place and naming it in the message.
  void Commit();

 private:
  std::filesystem::path target_;
  std::filesystem::path staging_;
  std::optional<FolderLock> lock_;
  bool force_ = false;
  bool committed_ = false;
};

}  // namespace odil::config
