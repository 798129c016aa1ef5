// Leaves of a porous crown as fixed objects (private to the simulator).
#pragma once

#include <cstdint>

#include "legofn/core/types.hpp"

namespace legofn::sim::detail {

/// Where a ray meets the first leaf of a crown, in the crown's (yawed, unscaled) frame.
struct LeafHit {
  double t = 0.0;               ///< range along the ray (m)
  Vec3 normal = Vec3::UnitZ();  ///< the leaf's surface normal at the hit
  bool hit = false;
};

/// The crown's frame is cut into small cells, each with one leaf fixed by a hash of (key, cell):
/// its place, its orientation and how readily it stops a beam. The ray o + t d (|d| = 1) is
/// followed cell by cell over [t_in, t_out], the stretch inside the crown's envelope, and stops
/// at the first cell whose leaf it meets (exponential free path, mean 1 / density).
LeafHit firstLeaf(const Vec3& o, const Vec3& d, double t_in, double t_out, double density_per_m,
                  std::uint64_t key);

}  // namespace legofn::sim::detail
