#pragma once

#include <vector>

#include "legofn/frontend/features.hpp"
#include "legofn/frontend/range_image.hpp"

namespace legofn {

struct GroundSegmentationConfig {
  /// Only beams pointing at least this far down can hit the ground (LeGO-LOAM: the lower 7-8 of
  /// 16 beams). A table threshold rather than a row count so that 16- to 128-beam sensors agree.
  double max_beam_elevation_rad = 0.0;
  /// Two vertically adjacent returns are ground when the line through them is inclined less than
  /// this from the sensor's horizontal plane (LeGO-LOAM: 10 deg).
  double max_slope_rad = 0.1745;
  /// Pitch of the sensor mount: the ground seen from the sensor is inclined by it.
  double sensor_pitch_rad = 0.0;
  /// A missing return (no echo, pixel collision) may be bridged by looking this many rows up.
  int max_row_gap = 2;
};

/// Per-pixel labels of the range image (see Label): kEmpty, kGround, or kOutlier for every other
/// return (clustering turns them into cluster ids). LeGO-LOAM's slope rule between vertically
/// adjacent pixels, but a pixel is ground only when its pairs with both the next filled pixel
/// below and above it (where they exist) are flat. LeGO-LOAM labels both pixels of any flat pair,
/// which calls an object point ground whenever the beam next to it misses the object and hits
/// the ground far behind; this rule instead leaves the ground pixel right at an object's foot
/// to the object's cluster.
std::vector<int> segment_ground(const RangeImage& image, const PointCloud& points,
                                const SensorModel& sensor, const GroundSegmentationConfig& config);

}  // namespace legofn
