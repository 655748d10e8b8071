#pragma once
// What makes the libraries perception uses repeat themselves bit for bit, so that a perception
// call is a pure function of its inputs: the same frames give the same estimate in any process,
// after any history of calls, on any machine and under any load (docs/config.md,
// "Reproducibility").
//
// Random state: Open3D draws from one process-wide engine, which it seeds from
// std::random_device on first use. Two of its functions that perception calls draw from it:
// PointCloud::SegmentPlane (RANSAC plane fit) and Fast Global Registration (tuple sampling).
// Each of those calls is preceded by SeedOpen3dEngine with a constant of its own call site, so
// its draws depend neither on the process nor on what ran before it.
//
// Threads: Open3D's registration sums over correspondences on OpenMP threads and merges the
// threads' partial sums (and correspondence lists) in the order the threads finish, and
// SegmentPlane's RANSAC threads take turns on the one engine; OpenCV's parallel_for_ splits
// work by thread count and gathers per-thread results (SIFT's keypoints) in an order that
// depends on it. Perception therefore runs both libraries on one thread: a trial uses one core
// for its computation, the renderer's threads aside (their pixels do not depend on
// scheduling).

#include <cstdint>

namespace odil::perception {

/// One thread for Open3D (OpenMP) and OpenCV. Open3D sizes most parallel regions with
/// utility::EstimateMaxThreads(), which reads the OpenMP setting only when OMP_NUM_THREADS is
/// set, and the physical core count otherwise: this sets both (the variable once per process,
/// overriding the user's; the calling thread's OpenMP setting each call), and OpenCV's
/// process-wide thread count once. Called by every perception class that calls either library,
/// and by trial::RunTrial and `odil playback` before the servo.
void UseOneLibraryThread();

/// Seeds Open3D's process-wide engine; called right before each Open3D call that draws from it,
/// with that call site's own constant. Not for concurrent use with another Open3D call.
void SeedOpen3dEngine(std::uint32_t seed);

}  // namespace odil::perception
