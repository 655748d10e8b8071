#include "odil/servo/global_worker.h"

#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace odil::servo {
namespace {

// The worker runs at this much lower priority than the loop (nice +10: the kernel's share is
// about 1/10 of the loop's while both want the core). On a core of its own it changes nothing;
// on a core shared with the loop, the loop's step pre-empts the registration instead of
// sharing the core with it. Which step takes a result never depends on it (kModelled).
constexpr int kWorkerNiceIncrement = 10;

// Linux keeps a nice value per thread: PRIO_PROCESS with a thread id changes that thread only.
// A refusal (a sandbox without the right) leaves it as it was: timing only, never a result.
void LowerThisThreadsPriority() {
  const id_t tid = static_cast<id_t>(gettid());
  errno = 0;
  const int nice_now = getpriority(PRIO_PROCESS, tid);
  if (errno != 0) return;
  (void)setpriority(PRIO_PROCESS, tid, nice_now + kWorkerNiceIncrement);
}

double MsSince(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
      .count();
}

}  // namespace

GlobalWorker::GlobalWorker(Job job, GlobalDelivery delivery, double latency_s)
    : job_(std::move(job)), delivery_(delivery), latency_s_(latency_s) {
  if (!job_) throw std::invalid_argument("GlobalWorker: empty job");
  if (!(std::isfinite(latency_s_) && latency_s_ >= 0.0)) {
    throw std::invalid_argument("GlobalWorker: latency_s must be finite and >= 0");
  }
}

GlobalWorker::~GlobalWorker() { Discard(); }

void GlobalWorker::Submit(const camera::RgbdFrame& frame, const geometry::Pose& X_RCg, double t_s) {
  if (busy()) throw std::logic_error("GlobalWorker::Submit: the previous frame is not delivered");
  due_t_s_ = t_s + latency_s_;
  // The copy is the worker's own: the loop's frame buffers are reused by the camera.
  pending_ = std::async(std::launch::async, [job = job_, frame = camera::Clone(frame), X_RCg, t_s] {
    LowerThisThreadsPriority();  // A new thread per job (std::launch::async): nothing adds up.
    const auto start = std::chrono::steady_clock::now();
    GlobalObservation observation = job(frame);
    observation.handed_over_t_s = t_s;
    observation.frame_stamp_s = frame.stamp_s;
    observation.X_RCg = X_RCg;
    observation.intrinsics = frame.intrinsics;
    observation.compute_ms = MsSince(start);
    return observation;
  });
}

std::optional<GlobalObservation> GlobalWorker::Poll(double t_s) {
  if (!busy()) return std::nullopt;
  if (delivery_ == GlobalDelivery::kModelled) {
    // Due by the loop's clock; 1 ns of slack for periods summed in floating point.
    if (t_s + 1e-9 < due_t_s_) return std::nullopt;
  } else if (pending_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) {
    return std::nullopt;
  }
  const auto start = std::chrono::steady_clock::now();
  GlobalObservation observation = pending_.get();  // Leaves pending_ invalid: not busy.
  observation.waited_ms = MsSince(start);
  observation.over_latency =
      delivery_ == GlobalDelivery::kModelled && observation.compute_ms > 1e3 * latency_s_;
  return observation;
}

void GlobalWorker::Discard() {
  if (!busy()) return;
  pending_.wait();
  pending_ = std::future<GlobalObservation>();
}

}  // namespace odil::servo
