#pragma once

#include <vector>

#include "legofn/core/sensor.hpp"
#include "legofn/core/types.hpp"

namespace legofn {

struct RangeImageConfig {
  /// Without a ring field a point goes to the beam of the table nearest to its elevation. Points
  /// more than this below the lowest or above the highest beam cannot come from the sensor and
  /// are dropped. It covers calibration offsets and the lasers' mount offsets from the sensor
  /// origin, which tilt close returns: KITTI's top HDL-64 beam (+2 deg) reads up to +3.8 deg.
  double elevation_tolerance_rad = 0.035;  // 2 deg
};

/// Rows x columns image of a sweep (paper step 1). Row 0 is the lowest beam, column 0 looks
/// backwards (azimuth -pi) and columns grow counter-clockwise seen from above.
struct RangeImage {
  int rows = 0;
  int cols = 0;
  std::vector<float> range_m;    ///< per pixel, 0 when empty
  std::vector<int> point_index;  ///< per pixel: index into Scan::points, -1 when empty
  int num_dropped_invalid = 0;   ///< NaN/inf, out of range or outside the vertical field of view

  int pixel(int row, int col) const { return row * cols + col; }
  bool empty(int pixel_id) const { return point_index[static_cast<std::size_t>(pixel_id)] < 0; }
};

/// Projects a sweep. Two returns falling into one pixel keep the closer one. Uses Scan::ring when
/// present (it must index the sensor's table), else the beam nearest in elevation, so that tables
/// with non-uniform spacing (HDL-64, Ouster) project correctly; a fixed (min, step) model does
/// not fit KITTI's HDL-64. Throws InvalidInput for an unusable sensor model or a malformed scan.
RangeImage project_to_range_image(const Scan& scan, const SensorModel& sensor,
                                  const RangeImageConfig& config = {});

/// Throws InvalidInput unless the model can build a range image (>= 2 ascending beams, ...).
void validate_sensor_model(const SensorModel& sensor);

}  // namespace legofn
