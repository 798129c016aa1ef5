#pragma once
// Internal: the overlap measure shared by the loop gates and the closer.
#include "legofn/core/types.hpp"
#include "legofn/util/kdtree.hpp"

namespace legofn::detail {

/// Share of the source points, moved by T_target_source, within distance_m of the target.
inline double overlap_ratio(const PointCloud& source, const PointCloud& target,
                            const Pose& T_target_source, double distance_m) {
  const KdTree tree(target);
  std::size_t close = 0;
  for (const Vec3& p : source) {
    std::size_t nn;
    double d2;
    if (tree.nearest(T_target_source * p, nn, d2) && d2 <= distance_m * distance_m) ++close;
  }
  return static_cast<double>(close) / static_cast<double>(source.size());
}

}  // namespace legofn::detail
