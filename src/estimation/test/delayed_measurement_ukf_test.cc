#include "odil/estimation/delayed_measurement_ukf.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include <Eigen/Cholesky>

#include "odil/geometry/so3.h"

namespace odil::estimation {
namespace {

using geometry::Pose;

const Pose kTruth(geometry::ExpSO3(Eigen::Vector3d(0.3, -1.2, 2.0)),
                  Eigen::Vector3d(0.45, -0.12, 0.21));

Matrix6d Diagonal(double translation_std_m, double rotation_std_rad) {
  Vector6d s;
  s << Eigen::Vector3d::Constant(translation_std_m), Eigen::Vector3d::Constant(rotation_std_rad);
  return s.array().square().matrix().asDiagonal();
}

struct Stamped {
  double stamp_s;
  Pose z;
  Matrix6d R;
};

// A stream like the servo's: wrist measurements every 0.1 s with a jitter of the stamps and
// correlated covariances, and every 0.5 s a coarse global one. Stamps strictly increase.
std::vector<Stamped> Stream(std::mt19937& rng, int count) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> jitter(0.0, 0.03);
  std::vector<Stamped> out;
  double t_s = 0.05;
  for (int i = 0; i < count; ++i) {
    t_s += 0.07 + jitter(rng);
    const bool global = i % 5 == 4;
    Matrix6d R = global ? Diagonal(0.02, 0.07) : Diagonal(0.004, 0.015);
    R(0, 4) = R(4, 0) = 0.3 * std::sqrt(R(0, 0) * R(4, 4));  // A correlated pair.
    Vector6d v;
    for (int k = 0; k < 6; ++k) v(k) = n(rng);
    v = Eigen::LLT<Matrix6d>(R).matrixL() * v;
    out.push_back({t_s, BoxPlus(kTruth, v), R});
  }
  return out;
}

// The plain filter fed the same measurements in stamp order, predicted to t_end_s.
BottleneckUkf InOrder(const BottleneckUkfOptions& options, double t0_s, const Pose& X_prior,
                      const Matrix6d& P_prior, std::vector<Stamped> stream, double t_end_s) {
  std::stable_sort(stream.begin(), stream.end(),
                   [](const Stamped& a, const Stamped& b) { return a.stamp_s < b.stamp_s; });
  BottleneckUkf ukf(options);
  EXPECT_TRUE(ukf.Initialize(X_prior, P_prior).ok());
  double t_s = t0_s;
  for (const Stamped& m : stream) {
    EXPECT_TRUE(ukf.Predict(m.stamp_s - t_s).ok());
    t_s = m.stamp_s;
    (void)ukf.Update(m.z, m.R);
  }
  EXPECT_TRUE(ukf.Predict(std::max(0.0, t_end_s - t_s)).ok());
  return ukf;
}

double MaxDifference(const BottleneckUkf& a, const BottleneckUkf& b) {
  const double mean = BoxMinus(a.robot_from_test_bottleneck(), b.robot_from_test_bottleneck())
                          .cwiseAbs()
                          .maxCoeff();
  const double covariance =
      (a.covariance() - b.covariance()).cwiseAbs().maxCoeff() / b.covariance().norm();
  return std::max(mean, covariance);
}

const Pose kPrior =
    BoxPlus(kTruth, (Vector6d() << 0.01, -0.008, 0.005, 0.02, -0.03, 0.01).finished());
const Matrix6d kPriorCovariance = Diagonal(0.02, 0.07);

TEST(DelayedMeasurementUkfOptions, DefaultsAreValidAndBadValuesAreNamed) {
  EXPECT_NO_THROW(DelayedMeasurementUkfOptions().Validate());
  DelayedMeasurementUkfOptions o;
  o.history_s = 0.0;
  EXPECT_THROW(o.Validate(), std::invalid_argument);
  o = DelayedMeasurementUkfOptions();
  o.max_history = 0;
  try {
    o.Validate();
    FAIL() << "max_history 0 was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_history"), std::string::npos) << e.what();
  }
  o = DelayedMeasurementUkfOptions();
  o.filter.gate_probability = 1.5;
  EXPECT_THROW(DelayedMeasurementUkf{o}, std::invalid_argument);
}

TEST(DelayedMeasurementUkf, MeasurementsInOrderGiveThePlainFilter) {
  std::mt19937 rng(11);
  const std::vector<Stamped> stream = Stream(rng, 40);
  DelayedMeasurementUkf delayed;
  ASSERT_TRUE(delayed.Initialize(0.0, kPrior, kPriorCovariance).ok());
  for (const Stamped& m : stream) {
    const StampedUpdateResult r = delayed.Update(m.stamp_s, m.z, m.R);
    EXPECT_FALSE(r.too_old);
    EXPECT_EQ(r.reprocessed, 0);
  }
  const double t_end_s = stream.back().stamp_s + 0.07;
  ASSERT_TRUE(delayed.AdvanceTo(t_end_s).ok());
  const BottleneckUkf plain =
      InOrder(BottleneckUkfOptions(), 0.0, kPrior, kPriorCovariance, stream, t_end_s);
  EXPECT_EQ(MaxDifference(delayed.filter(), plain), 0.0);
  EXPECT_EQ(delayed.filter().num_accepted(), plain.num_accepted());
  EXPECT_DOUBLE_EQ(delayed.now_s(), t_end_s);
}

// The servo's case: each global measurement arrives 0.4 s after its frame, after four wrist
// measurements stamped later; one wrist measurement is an outlier the gate must refuse either
// way. The posterior is the in-order filter's to rounding.
TEST(DelayedMeasurementUkf, LateMeasurementsGiveTheFilterThatHadThemInOrder) {
  std::mt19937 rng(12);
  std::vector<Stamped> stream = Stream(rng, 60);
  stream[23].z = BoxPlus(kTruth, (Vector6d() << 0.15, 0.0, 0.0, 0.0, 0.3, 0.0).finished());
  // Arrival order: a global measurement (every fifth) is held back until 0.4 s after its stamp.
  std::vector<Stamped> arrivals;
  std::vector<Stamped> held;
  for (const Stamped& m : stream) {
    while (!held.empty() && held.front().stamp_s + 0.4 <= m.stamp_s) {
      arrivals.push_back(held.front());
      held.erase(held.begin());
    }
    const bool global = m.R(0, 0) > 1e-4;
    (global ? held : arrivals).push_back(m);
  }
  arrivals.insert(arrivals.end(), held.begin(), held.end());
  ASSERT_EQ(arrivals.size(), stream.size());

  DelayedMeasurementUkf delayed;
  ASSERT_TRUE(delayed.Initialize(0.0, kPrior, kPriorCovariance).ok());
  int late = 0, reprocessed = 0;
  for (const Stamped& m : arrivals) {
    const StampedUpdateResult r = delayed.Update(m.stamp_s, m.z, m.R);
    ASSERT_FALSE(r.too_old) << "stamp " << m.stamp_s;
    if (r.reprocessed > 0) ++late;
    reprocessed += r.reprocessed;
  }
  EXPECT_GE(late, 10);
  EXPECT_GE(reprocessed, 3 * late);
  const double t_end_s = stream.back().stamp_s + 0.4;
  ASSERT_TRUE(delayed.AdvanceTo(t_end_s).ok());
  const BottleneckUkf plain =
      InOrder(BottleneckUkfOptions(), 0.0, kPrior, kPriorCovariance, stream, t_end_s);
  EXPECT_LT(MaxDifference(delayed.filter(), plain), 1e-12);
  EXPECT_EQ(delayed.filter().num_rejected(), plain.num_rejected());
  EXPECT_GE(plain.num_rejected(), 1);  // The outlier.

  // Fusing them as they arrive, at the arrival time, is not the same filter: the check above
  // could fail.
  BottleneckUkf naive;
  ASSERT_TRUE(naive.Initialize(kPrior, kPriorCovariance).ok());
  double arrival_s = 0.0;
  for (const Stamped& m : arrivals) {
    const double next_s = std::max(arrival_s, m.stamp_s);
    ASSERT_TRUE(naive.Predict(next_s - arrival_s).ok());
    arrival_s = next_s;
    (void)naive.Update(m.z, m.R);
  }
  ASSERT_TRUE(naive.Predict(t_end_s - arrival_s).ok());
  EXPECT_GT(MaxDifference(naive, plain), 1e-6);
}

// Linear case with an analytic answer: no process noise, measurements that differ from the
// prior in translation only. Then the filter is the information-weighted mean,
// P⁻¹ = P0⁻¹ + Σ R_i⁻¹, x = P (P0⁻¹ x0 + Σ R_i⁻¹ z_i), whatever the arrival order.
TEST(DelayedMeasurementUkf, ReversedArrivalsGiveTheInformationWeightedMean) {
  BottleneckUkfOptions static_filter;
  static_filter.process_noise_std.setZero();
  DelayedMeasurementUkfOptions options;
  options.filter = static_filter;
  const Pose X0(kTruth.rotation(), kTruth.translation());
  const Matrix6d P0 = Diagonal(0.02, 0.05);
  std::vector<Stamped> stream;
  const double stds[] = {0.003, 0.01, 0.005, 0.02, 0.004};
  const double offsets[] = {0.004, -0.006, 0.001, 0.015, -0.002};
  for (int i = 0; i < 5; ++i) {
    const Eigen::Vector3d dt(offsets[i], -0.5 * offsets[i], 0.3 * i * 1e-3);
    stream.push_back({0.1 * (i + 1), Pose(kTruth.rotation(), kTruth.translation() + dt),
                      Diagonal(stds[i], 0.02)});
  }
  DelayedMeasurementUkf delayed(options);
  ASSERT_TRUE(delayed.Initialize(0.0, X0, P0).ok());
  for (auto it = stream.rbegin(); it != stream.rend(); ++it) {
    EXPECT_TRUE(delayed.Update(it->stamp_s, it->z, it->R).accepted());
  }
  double information = 1.0 / (0.02 * 0.02);
  Eigen::Vector3d weighted = information * X0.translation();
  for (const Stamped& m : stream) {
    information += 1.0 / m.R(0, 0);
    weighted += m.z.translation() / m.R(0, 0);
  }
  const Eigen::Vector3d expected = weighted / information;
  EXPECT_LT((delayed.robot_from_test_bottleneck().translation() - expected).norm(), 1e-12);
  EXPECT_NEAR(delayed.covariance()(0, 0), 1.0 / information, 1e-15);
  EXPECT_LT(geometry::RotationDistance(delayed.robot_from_test_bottleneck(), kTruth), 1e-12);
}

// A late, precise measurement can turn an earlier verdict round: a measurement that agreed
// with a wide prior contradicts the state that the late one fixes, and is refused on
// reprocessing.
TEST(DelayedMeasurementUkf, ReprocessingGatesTheLaterMeasurementsAgain) {
  DelayedMeasurementUkfOptions options;
  options.filter.process_noise_std.setZero();
  DelayedMeasurementUkf delayed(options);
  ASSERT_TRUE(delayed.Initialize(0.0, kTruth, Diagonal(0.1, 0.1)).ok());
  const Pose off(kTruth.rotation(), kTruth.translation() + Eigen::Vector3d(0.05, 0.0, 0.0));
  ASSERT_TRUE(delayed.Update(1.0, off, Diagonal(0.01, 0.02)).accepted());  // NIS ≈ 0.25.
  const StampedUpdateResult late = delayed.Update(0.5, kTruth, Diagonal(0.001, 0.002));
  EXPECT_TRUE(late.accepted());
  EXPECT_EQ(late.reprocessed, 1);
  EXPECT_EQ(late.changed_verdicts, 1);  // 0.05² / (0.01² + 0.001²) ≈ 24.8 > 22.46.
  EXPECT_EQ(delayed.filter().num_rejected(), 1);
  EXPECT_EQ(delayed.filter().last_update().status, UkfStatus::kRejectedByGate);
  EXPECT_LT(geometry::TranslationDistance(delayed.robot_from_test_bottleneck(), kTruth), 1e-9);
}

TEST(DelayedMeasurementUkf, MeasurementsOlderThanTheHistoryAreRefusedAndChangeNothing) {
  DelayedMeasurementUkfOptions options;
  options.history_s = 1.0;
  DelayedMeasurementUkf delayed(options);
  const Matrix6d R = Diagonal(0.004, 0.015);
  EXPECT_EQ(delayed.Update(0.0, kTruth, R).update.status, UkfStatus::kNotInitialized);
  ASSERT_TRUE(delayed.Initialize(1.0, kPrior, kPriorCovariance).ok());
  EXPECT_TRUE(delayed.Update(0.9, kTruth, R).too_old);  // Before the prior's time.
  for (int i = 1; i <= 30; ++i) ASSERT_FALSE(delayed.Update(1.0 + 0.1 * i, kTruth, R).too_old);
  // Newest 4.0: the measurements from 3.0 on are kept, the state after 2.9 is the oldest.
  EXPECT_EQ(delayed.history_size(), 11);
  EXPECT_NEAR(delayed.oldest_stamp_s(), 2.9, 1e-9);
  const Pose mean = delayed.robot_from_test_bottleneck();
  const Matrix6d covariance = delayed.covariance();
  const StampedUpdateResult old = delayed.Update(2.5, kPrior, R);
  EXPECT_TRUE(old.too_old);
  EXPECT_FALSE(old.accepted());
  EXPECT_EQ(delayed.history_size(), 11);
  EXPECT_EQ(BoxMinus(delayed.robot_from_test_bottleneck(), mean).norm(), 0.0);
  EXPECT_EQ((delayed.covariance() - covariance).norm(), 0.0);
  // Within the history it is fused.
  EXPECT_FALSE(delayed.Update(3.05, kTruth, R).too_old);
}

TEST(DelayedMeasurementUkf, TheHistoryIsBoundedInCount) {
  DelayedMeasurementUkfOptions options;
  options.max_history = 8;
  DelayedMeasurementUkf delayed(options);
  ASSERT_TRUE(delayed.Initialize(0.0, kPrior, kPriorCovariance).ok());
  const Matrix6d R = Diagonal(0.004, 0.015);
  for (int i = 1; i <= 100; ++i) ASSERT_FALSE(delayed.Update(0.01 * i, kTruth, R).too_old);
  EXPECT_EQ(delayed.history_size(), 8);
  EXPECT_NEAR(delayed.oldest_stamp_s(), 0.92, 1e-12);
  EXPECT_TRUE(delayed.Update(0.915, kTruth, R).too_old);
}

TEST(DelayedMeasurementUkf, RefusedInputIsNotKept) {
  DelayedMeasurementUkf delayed;
  ASSERT_TRUE(delayed.Initialize(0.0, kPrior, kPriorCovariance).ok());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(delayed.Update(nan, kTruth, Diagonal(0.004, 0.015)).update.status,
            UkfStatus::kInvalidInput);
  Matrix6d not_spd = Diagonal(0.004, 0.015);
  not_spd(2, 2) = -1e-4;
  EXPECT_EQ(delayed.Update(0.1, kTruth, not_spd).update.status, UkfStatus::kInvalidInput);
  EXPECT_EQ(delayed.history_size(), 0);
  EXPECT_EQ(delayed.AdvanceTo(nan).status, UkfStatus::kInvalidInput);
  EXPECT_EQ(DelayedMeasurementUkf().AdvanceTo(1.0).status, UkfStatus::kNotInitialized);
  EXPECT_EQ(delayed.Initialize(nan, kPrior, kPriorCovariance).status, UkfStatus::kInvalidInput);
  EXPECT_TRUE(delayed.initialized());
}

// The estimate now is the newest state predicted once to now: asking more often, or asking
// about the past, changes nothing.
TEST(DelayedMeasurementUkf, ThePosteriorNowDoesNotDependOnHowOftenItIsAskedFor) {
  DelayedMeasurementUkf once, often;
  for (DelayedMeasurementUkf* f : {&once, &often}) {
    ASSERT_TRUE(f->Initialize(0.0, kPrior, kPriorCovariance).ok());
    ASSERT_TRUE(f->Update(0.2, kTruth, Diagonal(0.004, 0.015)).accepted());
  }
  for (int i = 3; i <= 20; ++i) ASSERT_TRUE(often.AdvanceTo(0.1 * i).ok());
  ASSERT_TRUE(often.AdvanceTo(0.5).ok());  // The past: no change.
  ASSERT_TRUE(once.AdvanceTo(2.0).ok());
  EXPECT_EQ(MaxDifference(once.filter(), often.filter()), 0.0);
  EXPECT_DOUBLE_EQ(often.now_s(), 2.0);
  // P grows by Q · 1.8 s after the update (a random walk).
  BottleneckUkf plain;
  ASSERT_TRUE(plain.Initialize(kPrior, kPriorCovariance).ok());
  ASSERT_TRUE(plain.Predict(0.2).ok());
  ASSERT_TRUE(plain.Update(kTruth, Diagonal(0.004, 0.015)).accepted());
  const Vector6d q = BottleneckUkfOptions().process_noise_std;
  const Matrix6d expected =
      plain.covariance() + Matrix6d(q.array().square().matrix().asDiagonal()) * 1.8;
  EXPECT_LT((once.covariance() - expected).cwiseAbs().maxCoeff(), 1e-18);
}

}  // namespace
}  // namespace odil::estimation
