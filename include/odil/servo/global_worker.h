#pragma once
// The global camera's perception off the control loop (issue 22). Stage 1's segmentation and
// registration, and the periodic re-check of stages 2-3, take 200-300 ms on one core: two to
// three 100 ms control periods, during which a loop that waited would hold its last command on
// stale data. So the loop hands the frame to a worker thread and goes on with the wrist camera
// and the control law every period; the result is used when it is delivered:
//   kModelled  (simulation, the default) at the first step at or after hand-over + latency_s of
//              loop time, waiting for the thread if it has not finished yet. Which step that is
//              depends only on the loop's clock, never on when the thread happens to finish, so
//              a trial stays a pure function of its seed. latency_s is chosen above the measured
//              compute time (ThreeStageServoOptions::global_latency_s, docs/servo.md); a result
//              that took longer than that in wall time is flagged (over_latency) for reports.
//   kWhenReady (a real robot) at the first step after the thread has finished.
// One job at a time: the loop asks for a global frame only when the worker is free. The job's
// thread runs at nice +10 below the loop's, so that on a shared core the loop pre-empts it.
// That changes wall times only (docs/servo.md, docs/results/issue22-loop-one-core/).

#include <functional>
#include <future>
#include <optional>
#include <vector>

#include "odil/camera/rgbd_frame.h"
#include "odil/geometry/pose.h"
#include "odil/perception/global_registration.h"
#include "odil/perception/segmenter.h"

namespace odil::servo {

/// What the global perception made of one frame: the segmentation and every candidate mask's
/// registration (perception::RegisterEachCandidate). The choice among them depends on the
/// servo's state (priors already rejected) and is made when the result is delivered.
struct GlobalObservation {
  double handed_over_t_s = 0.0;  ///< Loop time the frame was handed to the worker.
  double frame_stamp_s = 0.0;    ///< The frame's capture time.
  geometry::Pose X_RCg;          ///< The calibrated global camera pose at hand-over.
  camera::Intrinsics intrinsics;
  perception::SegmentationResult segmentation;
  std::vector<perception::CandidateRegistration> candidates;
  double compute_ms = 0.0;    ///< The worker's wall time: for reports, never for decisions.
  double waited_ms = 0.0;     ///< How long the delivering step waited for the thread.
  bool over_latency = false;  ///< kModelled: compute_ms exceeded the modelled latency.
};

enum class GlobalDelivery { kModelled, kWhenReady };

class GlobalWorker {
 public:
  /// The perception of one frame, run on the worker thread. It must not touch state the loop
  /// uses meanwhile (ThreeStageServo gives it the segmenter and registration only).
  using Job = std::function<GlobalObservation(const camera::RgbdFrame& frame)>;

  /// Throws std::invalid_argument for a negative or non-finite latency_s or an empty job.
  GlobalWorker(Job job, GlobalDelivery delivery, double latency_s);
  ~GlobalWorker();  ///< Waits for a running job (its result is dropped).
  GlobalWorker(const GlobalWorker&) = delete;
  GlobalWorker& operator=(const GlobalWorker&) = delete;

  /// A frame handed over and its result not yet delivered.
  bool busy() const { return pending_.valid(); }
  /// Hands a deep copy of `frame` to the worker at loop time t_s. Throws std::logic_error when
  /// busy().
  void Submit(const camera::RgbdFrame& frame, const geometry::Pose& X_RCg, double t_s);
  /// The result if it is due at loop time t_s (see the modes above), else nullopt. Rethrows
  /// what the job threw.
  std::optional<GlobalObservation> Poll(double t_s);
  /// Drops the pending result, if any (waits for the thread to finish).
  void Discard();

 private:
  Job job_;
  GlobalDelivery delivery_;
  double latency_s_;
  std::future<GlobalObservation> pending_;
  double due_t_s_ = 0.0;
};

}  // namespace odil::servo
