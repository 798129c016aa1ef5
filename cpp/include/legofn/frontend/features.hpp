#pragma once

#include <cstdint>
#include <vector>

#include "legofn/core/types.hpp"

namespace legofn {

/// Per-pixel label of the range image after segmentation (paper step 1).
enum class Label : std::int32_t { kEmpty = -2, kOutlier = -1, kGround = 0 };
// Cluster ids are 1, 2, ...: label > 0 means "segmented point of cluster <label>".

/// What one scan contributes after projection, segmentation and feature extraction, all in the
/// (de-skewed) LiDAR frame of that scan.
struct ScanFeatures {
  PointCloud edge_sharp;        ///< highest curvature per sector: odometry query points
  PointCloud edge_less_sharp;   ///< more edges: odometry targets and the map
  PointCloud planar_flat;       ///< lowest curvature ground points: odometry query points
  PointCloud planar_less_flat;  ///< downsampled surface points: odometry targets and the map
  PointCloud ground;            ///< all ground points
  PointCloud segmented;  ///< kept clusters + ground on every 5th column (the loop-closure cloud)
  std::vector<int> segmented_label;       ///< per segmented point: 0 ground, >0 cluster id
  std::vector<int> edge_less_sharp_row;   ///< range-image row (beam) of each edge_less_sharp point
  std::vector<int> planar_less_flat_row;  ///< range-image row of each planar_less_flat point
  int num_clusters = 0;
  int num_dropped_invalid = 0;  ///< NaN/inf or out of range
};

}  // namespace legofn
