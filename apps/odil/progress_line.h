#pragma once
// Progress of a long command on stderr (issue 7: "done/total, elapsed, ETA on a terminal and
// plain lines when not on a terminal"). On a terminal, Update() rewrites one status line in
// place; into a file or a pipe (CI logs), every Update() is its own line, so a log keeps the
// whole history and never holds carriage returns.

#include <chrono>
#include <string>

namespace odil::app {

class ProgressLine {
 public:
  enum Level { kQuiet, kNormal, kVerbose };

  /// `prefix` starts every line, e.g. "[bench tasks] ".
  ProgressLine(Level level, std::string prefix);

  /// A line that stays (clears a pending status line first). Nothing when quiet.
  void Line(const std::string& text) const;
  /// A line only --verbose shows.
  void Detail(const std::string& text) const;
  /// The status line: rewritten in place on a terminal, a plain line otherwise.
  void Update(const std::string& text) const;
  /// Ends the status line (a newline on a terminal if one is pending).
  void Finish() const;

  bool on_terminal() const { return tty_; }
  double elapsed_s() const;

 private:
  Level level_;
  std::string prefix_;
  bool tty_ = false;
  mutable bool pending_ = false;
  std::chrono::steady_clock::time_point start_;
};

/// "42 s", "12m05s", "2h03m"; "?" for a negative or non-finite duration (an unknown ETA).
std::string DurationText(double seconds);

}  // namespace odil::app
