#pragma once

#include <vector>

#include "legofn/frontend/range_image.hpp"

namespace legofn {

struct ClusteringConfig {
  /// Neighbouring pixels join one cluster when the angle between the beam and the line through
  /// both returns exceeds this (Bogoslavskyi & Stachniss: 10 deg). LeGO-LOAM's 60 deg cuts every
  /// surface seen at more than 30 deg incidence into column strips, which only its vertical-span
  /// exception keeps: on KITTI it clusters 6k of 57k non-ground returns (10 deg: 50k), and the
  /// cut ends move with the sensor, which biases the odometry.
  double angle_threshold_rad = 0.1745;
  /// Smaller clusters are noise (leaves, grass) and are dropped (paper step 1: 30 points).
  int min_cluster_points = 30;
  /// LeGO-LOAM's exception: keep a smaller cluster of at least span_min_points points when it
  /// spans span_min_rows rows (a thin vertical object such as a pole or trunk).
  bool vertical_span_exception = false;
  int span_min_points = 5;
  int span_min_rows = 3;
};

/// Breadth-first search over the 4-neighbourhood of the range image (columns wrap around) on the
/// pixels labelled kOutlier by segment_ground. Kept clusters get ids 1, 2, ...; pixels of
/// dropped clusters stay kOutlier. Returns the number of kept clusters.
int cluster_range_image(const RangeImage& image, const SensorModel& sensor,
                        const ClusteringConfig& config, std::vector<int>& labels);

}  // namespace legofn
