#include "progress_line.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace odil::app {

ProgressLine::ProgressLine(Level level, std::string prefix)
    : level_(level),
      prefix_(std::move(prefix)),
      tty_(isatty(STDERR_FILENO) == 1),
      start_(std::chrono::steady_clock::now()) {}

double ProgressLine::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void ProgressLine::Line(const std::string& text) const {
  if (level_ == kQuiet) return;
  if (pending_) {
    // The line goes where the status line was, and the status line comes back below it: lines
    // scroll up while the status stays at the bottom.
    std::fprintf(stderr, "\r\033[2K%s%s\n%s%s", prefix_.c_str(), text.c_str(), prefix_.c_str(),
                 status_.c_str());
  } else {
    std::fprintf(stderr, "%s%s\n", prefix_.c_str(), text.c_str());
  }
  std::fflush(stderr);
}

void ProgressLine::Detail(const std::string& text) const {
  if (level_ == kVerbose) Line(text);
}

void ProgressLine::Update(const std::string& text) const {
  if (level_ == kQuiet) return;
  if (tty_) {
    // \r + erase line: the status stays one line however often it changes.
    std::fprintf(stderr, "\r\033[2K%s%s", prefix_.c_str(), text.c_str());
    pending_ = true;
    status_ = text;
  } else {
    std::fprintf(stderr, "%s%s\n", prefix_.c_str(), text.c_str());
  }
  std::fflush(stderr);
}

void ProgressLine::Finish() const {
  if (pending_) {
    std::fputc('\n', stderr);
    pending_ = false;
  }
}

std::string DurationText(double s) {
  char b[32];
  if (!std::isfinite(s) || s < 0) return "?";
  if (s < 90) {
    std::snprintf(b, sizeof(b), "%.0f s", s);
  } else if (s < 5400) {
    std::snprintf(b, sizeof(b), "%dm%02ds", static_cast<int>(s) / 60, static_cast<int>(s) % 60);
  } else {
    std::snprintf(b, sizeof(b), "%dh%02dm", static_cast<int>(s) / 3600,
                  static_cast<int>(s) % 3600 / 60);
  }
  return b;
}

}  // namespace odil::app
