#include "odil/perception/random_seed.h"

#include <open3d/utility/Random.h>

namespace odil::perception {

void SeedLibraryRandomness(std::uint64_t seed) {
  open3d::utility::random::Seed(static_cast<int>(seed & 0x7fffffffu));
}

}  // namespace odil::perception
