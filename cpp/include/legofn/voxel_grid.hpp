#pragma once

#include "legofn/types.hpp"

namespace legofn {

/// Voxel-grid downsampling: one point per occupied voxel (the centroid of its points), in a
/// deterministic order (first occurrence). resolution_m <= 0 returns the cloud unchanged.
PointCloud voxel_downsample(const PointCloud& cloud, double resolution_m);

}  // namespace legofn
