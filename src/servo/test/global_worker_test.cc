#include "odil/servo/global_worker.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>

namespace odil::servo {
namespace {

camera::RgbdFrame SmallFrame(double stamp_s) {
  return camera::MakeFrame(camera::Intrinsics::FromFovY(8, 6, 1.0), stamp_s);
}

// A job that takes `ms` of wall time and marks its result with the frame's stamp.
GlobalWorker::Job SleepingJob(int ms) {
  return [ms](const camera::RgbdFrame& frame) {
    std::this_thread::sleep_for(std::chrono::milliseconds(ms));
    GlobalObservation o;
    o.segmentation.message = "frame " + std::to_string(frame.stamp_s);
    return o;
  };
}

// Issue 22: which step gets the result depends on the loop's clock only, never on how long
// the thread took: a quick job is held back until it is due, a slow one is waited for.
TEST(GlobalWorker, ModelledDeliveryIsAtHandOverPlusLatencyWhateverTheJobTakes) {
  for (const int job_ms : {0, 5, 150}) {
    // 2 s of latency: far above the slowest job even on a loaded machine (over_latency below).
    GlobalWorker worker(SleepingJob(job_ms), GlobalDelivery::kModelled, 2.0);
    worker.Submit(SmallFrame(0.9), geometry::Pose(), 1.0);
    EXPECT_TRUE(worker.busy());
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // A quick job is done now.
    EXPECT_FALSE(worker.Poll(1.0).has_value()) << job_ms;
    EXPECT_FALSE(worker.Poll(2.9).has_value()) << job_ms;
    const std::optional<GlobalObservation> o = worker.Poll(3.0);  // 1.0 + 2.0 in floating point.
    ASSERT_TRUE(o.has_value()) << job_ms;
    EXPECT_FALSE(worker.busy());
    EXPECT_EQ(o->handed_over_t_s, 1.0);
    EXPECT_EQ(o->frame_stamp_s, 0.9);
    EXPECT_EQ(o->segmentation.message, "frame " + std::to_string(0.9));
    EXPECT_GE(o->compute_ms, job_ms * 0.9);
    EXPECT_FALSE(o->over_latency);               // 150 ms < 2 s.
    EXPECT_FALSE(worker.Poll(3.1).has_value());  // Delivered once.
  }
}

TEST(GlobalWorker, ZeroLatencyDeliversInTheStepThatHandedTheFrameOver) {
  GlobalWorker worker(SleepingJob(30), GlobalDelivery::kModelled, 0.0);
  worker.Submit(SmallFrame(0.0), geometry::Pose(), 2.0);
  const std::optional<GlobalObservation> o = worker.Poll(2.0);
  ASSERT_TRUE(o.has_value());
  EXPECT_GE(o->waited_ms, 20.0);  // The step waited for the thread.
  EXPECT_TRUE(o->over_latency);   // 30 ms of compute against a modelled 0 ms.
}

TEST(GlobalWorker, WhenReadyDeliversOnceTheThreadHasFinished) {
  std::atomic<bool> release{false};
  GlobalWorker worker(
      [&](const camera::RgbdFrame&) {
        while (!release.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        return GlobalObservation();
      },
      GlobalDelivery::kWhenReady, 0.3);
  worker.Submit(SmallFrame(0.0), geometry::Pose(), 0.0);
  EXPECT_FALSE(worker.Poll(100.0).has_value());  // Not finished: the clock does not matter.
  release.store(true);
  std::optional<GlobalObservation> o;
  for (int i = 0; i < 2000 && !o; ++i) {
    o = worker.Poll(0.0);
    if (!o) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(o.has_value());
  EXPECT_FALSE(o->over_latency);  // Only the modelled delivery has a latency to keep.
}

TEST(GlobalWorker, OneFrameAtATimeAndTheJobsErrorsReachTheLoop) {
  GlobalWorker worker(
      [](const camera::RgbdFrame& frame) -> GlobalObservation {
        if (frame.stamp_s > 5.0) throw std::runtime_error("bad frame");
        return GlobalObservation();
      },
      GlobalDelivery::kModelled, 0.1);
  worker.Submit(SmallFrame(0.0), geometry::Pose(), 0.0);
  EXPECT_THROW(worker.Submit(SmallFrame(0.0), geometry::Pose(), 0.0), std::logic_error);
  ASSERT_TRUE(worker.Poll(0.1).has_value());
  worker.Submit(SmallFrame(6.0), geometry::Pose(), 1.0);
  EXPECT_THROW((void)worker.Poll(1.1), std::runtime_error);
  EXPECT_FALSE(worker.busy());
  worker.Submit(SmallFrame(0.0), geometry::Pose(), 2.0);  // Free again.
  worker.Discard();
  EXPECT_FALSE(worker.busy());
  EXPECT_THROW(GlobalWorker(nullptr, GlobalDelivery::kModelled, 0.1), std::invalid_argument);
  EXPECT_THROW(GlobalWorker(SleepingJob(0), GlobalDelivery::kModelled, -0.1),
               std::invalid_argument);
}

TEST(GlobalWorker, DestroyingItWithAJobRunningWaitsForTheJob) {
  std::atomic<bool> finished{false};
  {
    GlobalWorker worker(
        [&](const camera::RgbdFrame&) {
          std::this_thread::sleep_for(std::chrono::milliseconds(50));
          finished.store(true);
          return GlobalObservation();
        },
        GlobalDelivery::kModelled, 0.4);
    worker.Submit(SmallFrame(0.0), geometry::Pose(), 0.0);
  }
  EXPECT_TRUE(finished.load());
}

// This thread's nice value (Linux keeps one per thread).
int ThisThreadsNice() { return getpriority(PRIO_PROCESS, static_cast<id_t>(gettid())); }

// The worker runs below the loop's priority, so that on a shared core the loop's step pre-empts
// the registration; the loop's own thread, and the next job's thread, are not changed by it.
TEST(GlobalWorker, TheJobRunsAtALowerPriorityThanTheLoop) {
  const int loop_nice = ThisThreadsNice();
  for (int job = 0; job < 2; ++job) {
    int job_nice = -100;
    GlobalWorker worker(
        [&](const camera::RgbdFrame&) {
          job_nice = ThisThreadsNice();
          return GlobalObservation();
        },
        GlobalDelivery::kModelled, 0.0);
    worker.Submit(SmallFrame(0.0), geometry::Pose(), 0.0);
    ASSERT_TRUE(worker.Poll(0.0).has_value());
    EXPECT_EQ(job_nice, std::min(19, loop_nice + 10)) << "job " << job;
    EXPECT_EQ(ThisThreadsNice(), loop_nice);
  }
}

}  // namespace
}  // namespace odil::servo
