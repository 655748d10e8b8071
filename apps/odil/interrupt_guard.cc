#include "interrupt_guard.h"

#include <stdexcept>

namespace odil::app {
namespace {

std::atomic<bool> g_stop{false};

extern "C" void OnInterrupt(int /*signal*/) { g_stop.store(true); }

}  // namespace

InterruptGuard::InterruptGuard() {
  g_stop.store(false);
  struct sigaction action {};
  action.sa_handler = OnInterrupt;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESETHAND;
  sigaction(SIGINT, &action, &previous_int_);
  sigaction(SIGTERM, &action, &previous_term_);
}

InterruptGuard::~InterruptGuard() {
  sigaction(SIGINT, &previous_int_, nullptr);
  sigaction(SIGTERM, &previous_term_, nullptr);
}

const std::atomic<bool>& InterruptGuard::flag() { return g_stop; }

void StopIfInterrupted(const InterruptGuard& guard, const std::string& command, std::size_t done,
                       std::size_t total, const std::string& what) {
  if (!guard.interrupted()) return;
  throw std::runtime_error(command + " interrupted (Ctrl-C or SIGTERM) after " +
                           std::to_string(done) + " of " + std::to_string(total) + " " + what +
                           "; nothing written");
}

}  // namespace odil::app
