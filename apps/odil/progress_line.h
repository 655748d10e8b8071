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

  /// A line that stays; on a terminal it goes above the status line, which stays at the
  /// bottom. Nothing when quiet.
  void Line(const std::string& text) const;
  /// A line only --verbose shows.
  void Detail(const std::string& text) const;
  /// The status line: rewritten in place on a terminal, a plain line otherwise.
  void Update(const std::string& text) const;
  /// Ends the status line: it stays as the last line (a newline on a terminal if one is
  /// pending), and later lines go below it.
  void Finish() const;

  bool on_terminal() const { return tty_; }
  Level level() const { return level_; }
  double elapsed_s() const;

 private:
  Level level_;
  std::string prefix_;
  bool tty_ = false;
  mutable bool pending_ = false;
  mutable std::string status_;  ///< The pending status line's text (terminal only).
  std::chrono::steady_clock::time_point start_;
};

/// "42 s", "12m05s", "2h03m"; "?" for a negative or non-finite duration (an unknown ETA).
std::string DurationText(double seconds);

}  // namespace odil::app
