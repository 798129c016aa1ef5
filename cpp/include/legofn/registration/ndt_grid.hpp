#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>

#include "legofn/types.hpp"

namespace legofn::registration {

/// The target as normal distributions on a voxel grid (paper eq. 6-7): every cell with at least
/// min_points points keeps its mean and inverse covariance.
class NdtGrid {
 public:
  struct Cell {
    Vec3 mean;
    Mat3 inverse_covariance;
  };

  NdtGrid(const PointCloud& points, double resolution_m, int min_points);

  /// Cells around p: its own and, with neighbors, the 6 sharing a face (PCL's DIRECT7).
  /// Writes up to 7 pointers and returns how many.
  int lookup(const Vec3& p, bool neighbors, const Cell** out) const;

  std::size_t size() const { return cells_.size(); }
  double resolution_m() const { return resolution_m_; }

 private:
  std::int64_t key(const Eigen::Vector3i& v) const;
  double resolution_m_;
  std::vector<Cell> cells_;
  std::unordered_map<std::int64_t, std::size_t> index_;
};

}  // namespace legofn::registration
