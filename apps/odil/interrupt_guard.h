#pragma once
// Ctrl-C (SIGINT) and SIGTERM (what `kill`, a scheduler or a closing terminal sends) for the
// commands that run the simulation: while an InterruptGuard lives, either one sets a flag that
// the command reads at its next check (a control period, a part of the world's construction),
// so that it stops cleanly (robot stopped, results flushed and marked incomplete, or nothing
// written) instead of dying with half-written files. A second signal of the same kind kills
// the process (SA_RESETHAND: the default action is back after the first).

#include <signal.h>

#include <atomic>
#include <cstddef>
#include <string>

namespace odil::app {

class InterruptGuard {
 public:
  InterruptGuard();   ///< Clears the flag and installs the handler for both signals.
  ~InterruptGuard();  ///< Puts the previous handlers back.
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;
  bool interrupted() const { return flag().load(); }
  /// The flag the handler sets, for the options that take one (TrialOptions::stop,
  /// WorldOptions::stop, DemonstratorOptions::stop). One per process.
  static const std::atomic<bool>& flag();

 private:
  struct sigaction previous_int_ {};
  struct sigaction previous_term_ {};
};

/// Throws "<command> interrupted (Ctrl-C or SIGTERM) after <done> of <total> <what>; nothing
/// written" if `guard` saw a signal: for the loops of the benchmarks that write their folder only
/// at the end.
void StopIfInterrupted(const InterruptGuard& guard, const std::string& command, std::size_t done,
                       std::size_t total, const std::string& what = "scenes");

}  // namespace odil::app
