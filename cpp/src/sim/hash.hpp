// Hashes of the simulator's fixed world (private): the same bits whatever order rays, sweeps
// and cells are visited in.
#pragma once

#include <cstdint>

namespace legofn::sim::detail {

/// The last steps of splitmix64 (Steele et al., 2014): a mixed 64-bit state to a uniform
/// number in [0, 1).
inline double mixToUniform(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

}  // namespace legofn::sim::detail
