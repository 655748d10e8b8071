#include "odil/perception/random_seed.h"

#include <omp.h>
#include <open3d/utility/Random.h>

#include <opencv2/core/utility.hpp>

#include <cstdlib>
#include <mutex>

namespace odil::perception {

void SeedOpen3dEngine(std::uint32_t seed) {
  open3d::utility::random::Seed(static_cast<int>(seed & 0x7fffffffu));
}

void UseOneLibraryThread() {
  static std::once_flag once;
  // setenv is not thread-safe against concurrent getenv; once, before perception's first
  // Open3D call, while no Open3D call is running.
  std::call_once(once, [] {
    setenv("OMP_NUM_THREADS", "1", /*overwrite=*/1);
    cv::setNumThreads(1);
  });
  omp_set_num_threads(1);
}

}  // namespace odil::perception
