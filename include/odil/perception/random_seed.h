#pragma once
// The global random generators of the libraries perception uses. Open3D's Fast Global
// Registration samples correspondence tuples from Open3D's process-wide generator, so stage 1
// (and the FGR+ICP baseline) repeats bit for bit only if that generator starts from the same
// state: trial::RunTrial and `odil playback` seed it with the trial seed before the servo.

#include <cstdint>

namespace odil::perception {

/// Seeds Open3D's global generator (only the low 31 bits of `seed` are used).
void SeedLibraryRandomness(std::uint64_t seed);

}  // namespace odil::perception
