#include "legofn/voxel_grid.hpp"

#include <cmath>
#include <cstdint>
#include <unordered_map>

namespace legofn {

namespace {

struct VoxelKeyHash {
  std::size_t operator()(const Eigen::Vector3i& k) const {
    // Large primes (Teschner et al. 2003 spatial hashing).
    return (static_cast<std::size_t>(k.x()) * 73856093u) ^
           (static_cast<std::size_t>(k.y()) * 19349669u) ^
           (static_cast<std::size_t>(k.z()) * 83492791u);
  }
};

}  // namespace

PointCloud voxel_downsample(const PointCloud& cloud, double resolution_m) {
  if (resolution_m <= 0.0) return cloud;
  const double inv = 1.0 / resolution_m;
  std::unordered_map<Eigen::Vector3i, std::size_t, VoxelKeyHash> slot;
  slot.reserve(cloud.size());
  PointCloud sums;
  std::vector<int> counts;
  for (const Vec3& p : cloud) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3i key = (p * inv).array().floor().cast<int>();
    auto [it, inserted] = slot.try_emplace(key, sums.size());
    if (inserted) {
      sums.push_back(p);
      counts.push_back(1);
    } else {
      sums[it->second] += p;
      ++counts[it->second];
    }
  }
  for (std::size_t i = 0; i < sums.size(); ++i) sums[i] /= counts[i];
  return sums;
}

}  // namespace legofn
