#pragma once

#include <cstdint>
#include <vector>

#include "legofn/core/types.hpp"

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
  const std::vector<Cell>& cells() const { return cells_; }
  /// Index in cells() of a pointer returned by lookup().
  std::size_t index_of(const Cell* cell) const {
    return static_cast<std::size_t>(cell - cells_.data());
  }
  double resolution_m() const { return resolution_m_; }

 private:
  std::int64_t key(const Eigen::Vector3i& v) const;
  std::size_t slot(std::int64_t key) const;  // open addressing: the key's slot or an empty one
  double resolution_m_;
  std::vector<Cell> cells_;
  // Cell index by key in a power-of-two table with linear probing: NDT looks a cell up for
  // every source point at every evaluation, and std::unordered_map's node chasing was the
  // largest part of fn's NDT step.
  std::vector<std::int64_t> keys_;
  std::vector<std::int32_t> cell_of_slot_;  // -1: empty
  std::size_t mask_ = 0;
};

}  // namespace legofn::registration
