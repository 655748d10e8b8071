#include "odil/estimation/delayed_measurement_ukf.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace odil::estimation {

using geometry::Pose;

namespace {

const DelayedMeasurementUkfOptions& Validated(const DelayedMeasurementUkfOptions& options) {
  options.Validate();
  return options;
}

UkfUpdateResult InvalidInput(const char* message) {
  UkfUpdateResult result;
  result.status = UkfStatus::kInvalidInput;
  result.message = message;
  return result;
}

}  // namespace

void DelayedMeasurementUkfOptions::Validate() const {
  filter.Validate();
  if (!(std::isfinite(history_s) && history_s > 0.0 && history_s <= 60.0)) {
    throw std::invalid_argument(
        "estimation::DelayedMeasurementUkfOptions: history_s must be within (0, 60] s");
  }
  if (max_history < 1 || max_history > 4096) {
    throw std::invalid_argument(
        "estimation::DelayedMeasurementUkfOptions: max_history must be within [1, 4096]");
  }
}

DelayedMeasurementUkf::DelayedMeasurementUkf(const DelayedMeasurementUkfOptions& options)
    : options_(Validated(options)), base_(options_.filter), current_(options_.filter) {}

UkfResult DelayedMeasurementUkf::Initialize(double t_s, const Pose& X_RBt_prior,
                                            const Matrix6d& P_prior) {
  if (!std::isfinite(t_s)) return {UkfStatus::kInvalidInput, "initialization time is not finite"};
  BottleneckUkf fresh(options_.filter);
  const UkfResult init = fresh.Initialize(X_RBt_prior, P_prior);
  if (!init.ok()) return init;
  initialized_ = true;
  base_ = fresh;
  base_t_s_ = t_s;
  kept_.clear();
  current_ = std::move(fresh);
  now_s_ = t_s;
  return init;
}

BottleneckUkf DelayedMeasurementUkf::PredictedFrom(int index, double stamp_s) const {
  BottleneckUkf filter = index < 0 ? base_ : kept_[index].after;
  const double from_s = index < 0 ? base_t_s_ : kept_[index].stamp_s;
  // A failed prediction (a rotation covariance too wide for the sigma points) leaves the filter
  // as it was, as in the servo's own Predict calls; the update then judges it.
  (void)filter.Predict(std::max(0.0, stamp_s - from_s));
  return filter;
}

StampedUpdateResult DelayedMeasurementUkf::Update(double stamp_s, const Pose& z,
                                                  const Matrix6d& R) {
  StampedUpdateResult result;
  if (!initialized_) {
    result.update.status = UkfStatus::kNotInitialized;
    result.update.message = "update before initialization";
    return result;
  }
  if (!std::isfinite(stamp_s)) {
    result.update = InvalidInput("measurement stamp is not finite");
    return result;
  }
  if (stamp_s < base_t_s_) {
    result.too_old = true;
    result.update.status = UkfStatus::kInvalidInput;
    result.update.message = "measurement older than the oldest state kept";
    return result;
  }
  // After every kept measurement stamped at or before this one (equal stamps: arrival order).
  const auto at = std::upper_bound(kept_.begin(), kept_.end(), stamp_s,
                                   [](double t, const Kept& k) { return t < k.stamp_s; });
  const int index = static_cast<int>(at - kept_.begin());
  BottleneckUkf filter = PredictedFrom(index - 1, stamp_s);
  result.update = filter.Update(z, R);
  if (result.update.status == UkfStatus::kInvalidInput ||
      result.update.status == UkfStatus::kNotInitialized) {
    return result;  // Nothing to keep: the input itself was refused.
  }
  Kept kept{stamp_s, z, R, result.update.accepted(), std::move(filter)};
  kept_.insert(at, std::move(kept));
  // Fuse the later measurements again, in order, each gated against its new prior.
  for (int i = index + 1; i < static_cast<int>(kept_.size()); ++i) {
    Kept& later = kept_[i];
    BottleneckUkf refiltered = PredictedFrom(i - 1, later.stamp_s);
    const bool accepted = refiltered.Update(later.z, later.R).accepted();
    if (accepted != later.accepted) ++result.changed_verdicts;
    later.accepted = accepted;
    later.after = std::move(refiltered);
    ++result.reprocessed;
  }
  now_s_ = std::max(now_s_, stamp_s);
  Forget();
  RefreshCurrent();
  return result;
}

UkfResult DelayedMeasurementUkf::AdvanceTo(double t_s) {
  if (!initialized_) return {UkfStatus::kNotInitialized, "predict before initialization"};
  if (!std::isfinite(t_s)) return {UkfStatus::kInvalidInput, "prediction time is not finite"};
  now_s_ = std::max(now_s_, t_s);
  RefreshCurrent();
  return {UkfStatus::kOk, ""};
}

void DelayedMeasurementUkf::RefreshCurrent() {
  // Always from the newest kept state in one prediction, so the posterior now does not depend
  // on how often the caller asked for it.
  current_ = PredictedFrom(static_cast<int>(kept_.size()) - 1, now_s_);
}

void DelayedMeasurementUkf::Forget() {
  if (kept_.empty()) return;
  const double newest_s = kept_.back().stamp_s;
  while (static_cast<int>(kept_.size()) > options_.max_history ||
         (!kept_.empty() && kept_.front().stamp_s < newest_s - options_.history_s)) {
    base_ = std::move(kept_.front().after);
    base_t_s_ = kept_.front().stamp_s;
    kept_.pop_front();
  }
}

}  // namespace odil::estimation
