#include "odil/config/output_dir.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <system_error>

#include "odil/config/user_path.h"
#include "odil/config/yaml_node.h"

namespace odil::config {

namespace fs = std::filesystem;

namespace {

// The path with links and `..` resolved as far as it exists (never throws).
fs::path Resolved(const fs::path& p) {
  std::error_code ec;
  fs::path r = fs::weakly_canonical(fs::absolute(p, ec), ec);
  return ec ? fs::absolute(p, ec).lexically_normal() : r;
}

// True if `inner` is `outer` or lies below it (both resolved).
bool Within(const fs::path& inner, const fs::path& outer) {
  auto i = inner.begin();
  for (auto o = outer.begin(); o != outer.end(); ++o, ++i) {
    if (o->empty()) continue;  // A trailing separator.
    if (i == inner.end() || *i != *o) return false;
  }
  return true;
}

}  // namespace

std::string InputOverlap(const fs::path& folder, const std::vector<fs::path>& inputs) {
  const fs::path resolved_folder = Resolved(folder);
  for (const fs::path& input : inputs) {
    if (input.empty()) continue;
    const fs::path resolved_input = Resolved(input);
    if (Within(resolved_input, resolved_folder))
      return "holds this command's input " + input.string();
    if (Within(resolved_folder, resolved_input)) {
      return "lies inside this command's input " + input.string();
    }
  }
  return "";
}

OutputDir::OutputDir(const fs::path& target, bool force, const std::vector<fs::path>& inputs)
    : target_(target), force_(force) {
  if (target.empty()) throw ConfigError("output folder: empty path");
  std::error_code ec;
  target_ = fs::absolute(target, ec);
  if (ec) throw ConfigError(target.string() + ": invalid output path");
  if (target_.filename().empty()) target_ = target_.parent_path();  // Trailing slash.
  const PathStatus status = InspectPath(target_);
  if (status.kind == PathKind::kUnreadable) {
    throw ConfigError(ShownText(target.string()) +
                      ": cannot use as an output folder: " + status.error);
  }
  const fs::path parent = target_.parent_path();
  if (!PathExists(parent)) {
    fs::create_directories(parent, ec);
    if (ec) throw ConfigError(target.string() + ": cannot create parent folder: " + ec.message());
  }
  if (access(parent.c_str(), W_OK) != 0) {
    throw ConfigError(target.string() + ": parent folder is not writable");
  }
  // Locked before the checks below, so that a second command cannot pass them while the first
  // is writing.
  lock_.emplace(target_, target);
  try {
    if (status.kind != PathKind::kMissing) {
      if (status.kind != PathKind::kDirectory) {
        throw ConfigError(target.string() +
                          ": exists and is not a folder (refusing to replace it)");
      }
      if (!fs::is_empty(target_, ec)) {
        if (const std::string overlap = InputOverlap(target_, inputs); !overlap.empty()) {
          throw ConfigError(target.string() + ": refusing to replace this folder: it " + overlap +
                            " (choose another output folder)");
        }
        if (!force_) {
          throw ConfigError(target.string() +
                            ": folder exists and is not empty (use --force to replace it)");
        }
      }
    }
    // Staging folders of this target are made only under its lock, so any left while we hold
    // it belong to commands that were killed (SIGKILL, a power cut): hidden, half-written, ours.
    const std::string prefix = "." + target_.filename().string() + ".partial-";
    for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
      if (it->path().filename().string().rfind(prefix, 0) == 0) {
        std::error_code remove_ec;
        fs::remove_all(it->path(), remove_ec);
      }
    }
    ec.clear();
    staging_ = parent / (prefix + std::to_string(getpid()));
    fs::remove_all(staging_, ec);
    fs::create_directories(staging_, ec);
    if (ec) throw ConfigError(target.string() + ": cannot create a folder here: " + ec.message());
  } catch (...) {
    lock_.reset();  // The destructor does not run for a constructor that throws.
    throw;
  }
}

FolderLock::FolderLock(const fs::path& folder, const fs::path& shown) {
  const fs::path lock_path = folder.parent_path() / ("." + folder.filename().string() + ".lock");
  // A lock file that another command unlinked between our open and our flock is not the lock:
  // retry on the file that is now at the path (at most a few times: each retry means another
  // command finished in between).
  for (int attempt = 0; attempt < 5; ++attempt) {
    const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      throw ConfigError(shown.string() + ": cannot create the lock file " + lock_path.string() +
                        ": " + std::strerror(errno));
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      std::string holder;
      std::ifstream(lock_path) >> holder;
      ::close(fd);
      if (err == EWOULDBLOCK) {
        throw ConfigError(shown.string() + ": another odil command" +
                          (holder.empty() ? "" : " (process " + holder + ")") +
                          " is writing this folder; wait for it to finish or choose another "
                          "output folder");
      }
      throw ConfigError(shown.string() + ": cannot lock " + lock_path.string() + ": " +
                        std::strerror(err));
    }
    struct stat held {
    }, now{};
    if (::fstat(fd, &held) == 0 && ::stat(lock_path.c_str(), &now) == 0 &&
        held.st_ino == now.st_ino && held.st_dev == now.st_dev) {
      const std::string pid = std::to_string(::getpid()) + "\n";
      if (::ftruncate(fd, 0) == 0) {
        (void)!::write(fd, pid.data(), pid.size());
      }
      path_ = lock_path;
      fd_ = fd;
      return;
    }
    ::close(fd);
  }
  throw ConfigError(shown.string() + ": could not lock the output folder (it kept changing)");
}

OutputDir::~OutputDir() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
}

FolderLock::~FolderLock() {
  ::unlink(path_.c_str());  // Before the unlock: a command that opened it retries.
  ::close(fd_);
}

void OutputDir::Commit() {
  std::error_code ec;
  fs::path old;
  if (fs::exists(target_, ec)) {
    old = target_.parent_path() /
          ("." + target_.filename().string() + ".old-" + std::to_string(getpid()));
    fs::remove_all(old, ec);
    fs::rename(target_, old, ec);
    if (ec) {
      throw ConfigError(target_.string() + ": cannot replace the folder (" + ec.message() +
                        "); results are in " + staging_.string());
    }
  }
  fs::rename(staging_, target_, ec);
  if (ec) {
    if (!old.empty()) fs::rename(old, target_, ec);  // Put the user's folder back.
    throw ConfigError(target_.string() + ": cannot move results into place; they are in " +
                      staging_.string());
  }
  committed_ = true;
  if (!old.empty()) fs::remove_all(old, ec);
}

}  // namespace odil::config
