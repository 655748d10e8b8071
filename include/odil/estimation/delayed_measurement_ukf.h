#pragma once
// The bottleneck UKF with measurements fused at the time their frames were captured (issue 22).
//
// A measurement reaches the servo late: a wrist frame shows the world timing.wrist_frame_age_s
// before the step reads it, and a global-camera result is delivered global_latency_s after its
// frame was handed over. Meanwhile later measurements may already have been fused. Fusing a
// late measurement as if it were new would put it after those, with the process noise of the
// wrong interval, and gate it against a state it was never a measurement of.
//
// The method is filter recalculation, "reprocessing": the exact answer that the one-step
// out-of-sequence-measurement updates approximate (Bar-Shalom, Chen and Mallick, IEEE Trans.
// Aerospace and Electronic Systems 40(1), 2004), affordable here because the state is
// six-dimensional and the history short (docs/ukf.md). Keep the filter's state after
// each measurement of the last history_s seconds, and when a measurement stamped t_c arrives,
// take the state after the last measurement stamped at or before t_c, predict it to t_c, fuse
// the late measurement there, then predict and fuse every later kept measurement again, in
// stamp order, each gated anew. The result is the filter that would have run had every
// measurement arrived in order: exact, not an approximation, at the cost of one unscented
// update per re-fused measurement (tens of microseconds; at most max_history of them).
//
// Time: stamps are seconds on the loop's clock (frame stamps). now_s() is the newest time the
// filter has been asked about (AdvanceTo) or fused at; filter() is the posterior predicted to
// it. A stamp after now_s() moves now_s() there.

#include <deque>

#include "odil/estimation/bottleneck_ukf.h"

namespace odil::estimation {

struct DelayedMeasurementUkfOptions {
  BottleneckUkfOptions filter;
  /// How far behind the newest measurement a late one may still be fused (s). 2 s is twice
  /// the largest frame age the realistic world allows (1 s, docs/reality-gap.md) and five times
  /// the global camera's modelled latency (0.4 s); older measurements are refused (too_old).
  double history_s = 2.0;
  /// At most this many measurements are kept for reprocessing, which bounds the cost of a late
  /// one. The servo fuses up to two wrist measurements per 0.1 s step (features and shape), 40
  /// in 2 s, and a global one per re-check period.
  int max_history = 64;

  /// Throws std::invalid_argument naming the field unless every value is finite and in range.
  void Validate() const;
};

/// The result of one stamped measurement.
struct StampedUpdateResult {
  /// The measurement's own update, gated against the state at its stamp. Meaningless when
  /// too_old.
  UkfUpdateResult update;
  /// The stamp is before the oldest state kept: nothing was fused, the filter is unchanged.
  bool too_old = false;
  /// Later measurements fused again after this one (0 for a measurement in order).
  int reprocessed = 0;
  /// Of those, how many the gate now judged differently (accepted <-> rejected).
  int changed_verdicts = 0;
  bool accepted() const { return !too_old && update.accepted(); }
};

class DelayedMeasurementUkf {
 public:
  /// Throws std::invalid_argument on bad options.
  explicit DelayedMeasurementUkf(
      const DelayedMeasurementUkfOptions& options = DelayedMeasurementUkfOptions());

  /// (Re)starts the filter at X_RBt_prior, P_prior, valid from t_s on; forgets every kept
  /// measurement. On failure (see BottleneckUkf::Initialize) nothing changes. A non-finite t_s
  /// is kInvalidInput.
  [[nodiscard]] UkfResult Initialize(double t_s, const geometry::Pose& X_RBt_prior,
                                     const Matrix6d& P_prior);

  /// Fuses z (R on z ⊖ X_RBt, in R) as a measurement taken at stamp_s: in order when stamp_s is
  /// at or after every kept measurement, otherwise by reprocessing the later ones. kInvalidInput
  /// for a non-finite stamp or input the filter refuses (non-finite z, R not SPD);
  /// kNotInitialized before Initialize; too_old before the oldest kept state.
  [[nodiscard]] StampedUpdateResult Update(double stamp_s, const geometry::Pose& z,
                                           const Matrix6d& R);

  /// Predicts the posterior to t_s (the estimate now); a t_s before now_s() changes nothing.
  /// kNotInitialized before Initialize, kInvalidInput for a non-finite t_s.
  [[nodiscard]] UkfResult AdvanceTo(double t_s);

  bool initialized() const { return initialized_; }
  /// The posterior at now_s() given every measurement fused so far, in stamp order; its
  /// last_update(), counts and consecutive_rejections() are those of that order too.
  const BottleneckUkf& filter() const { return current_; }
  const geometry::Pose& robot_from_test_bottleneck() const {
    return current_.robot_from_test_bottleneck();
  }
  const Matrix6d& covariance() const { return current_.covariance(); }
  double now_s() const { return now_s_; }
  /// Measurements kept for reprocessing, and the time of the oldest state a late one can start
  /// from (Initialize's time, or the stamp of the newest measurement let go).
  int history_size() const { return static_cast<int>(kept_.size()); }
  double oldest_stamp_s() const { return base_t_s_; }
  const DelayedMeasurementUkfOptions& options() const { return options_; }

 private:
  struct Kept {
    double stamp_s = 0.0;
    geometry::Pose z;
    Matrix6d R;
    bool accepted = false;
    BottleneckUkf after;  ///< The filter right after this measurement (at stamp_s).
  };

  // The filter after the index-th kept measurement (or the base before them) predicted to
  // stamp_s >= its time.
  BottleneckUkf PredictedFrom(int index, double stamp_s) const;
  void RefreshCurrent();
  void Forget();

  DelayedMeasurementUkfOptions options_;
  bool initialized_ = false;
  BottleneckUkf base_;  ///< The state at base_t_s_, before every kept measurement.
  double base_t_s_ = 0.0;
  std::deque<Kept> kept_;  ///< Stamp order; equal stamps in arrival order.
  BottleneckUkf current_;
  double now_s_ = 0.0;
};

}  // namespace odil::estimation
