#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>

#include "legofn/core/types.hpp"

namespace legofn {

/// Voxel-grid downsampling: one point per occupied voxel (the centroid of its points), in a
/// deterministic order (first occurrence). resolution_m <= 0 returns the cloud unchanged.
PointCloud voxel_downsample(const PointCloud& cloud, double resolution_m);

/// voxel_downsample at resolution_m, with the voxel enlarged until at most max_points remain
/// (max_points <= 0: no cap). Always downsamples the input itself, so the points kept are
/// centroids of one grid, not of a grid of centroids.
PointCloud voxel_downsample_capped(const PointCloud& cloud, double resolution_m, int max_points);

/// A voxel grid that points can enter and leave again: centroids() is voxel_downsample of the
/// points present (the same voxels and centroids up to rounding; another point order). A sliding
/// window of clouds (the sub-map) then costs the clouds that enter and leave, not the window.
class VoxelMap {
 public:
  explicit VoxelMap(double resolution_m);  ///< > 0

  void add(const PointCloud& points);
  /// Removes points added before (the same coordinates, so they fall in the same voxels).
  void remove(const PointCloud& points);
  PointCloud centroids() const;
  std::size_t size() const { return slots_.size(); }  ///< occupied voxels
  double resolution_m() const { return resolution_m_; }

 private:
  struct KeyHash {
    std::size_t operator()(const Eigen::Vector3i& k) const;
  };
  struct Cell {
    Vec3 sum = Vec3::Zero();
    int count = 0;
  };
  Eigen::Vector3i key(const Vec3& p) const;

  double resolution_m_, inv_;
  std::unordered_map<Eigen::Vector3i, std::uint32_t, KeyHash> slots_;
  std::vector<Cell> cells_;  // by slot; count 0: free
  std::vector<std::uint32_t> free_slots_;
};

}  // namespace legofn
