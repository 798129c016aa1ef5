#pragma once

#include <string>
#include <vector>

namespace legofn {

/// Geometry of a spinning multi-beam LiDAR, enough to build its range image.
/// Presets (rs16, vlp16, hdl32, hdl64, os1-64, os1-128, generic) live in config/sensors/*.yaml
/// and are loaded by Python; the core only sees this struct.
struct SensorModel {
  std::string name = "generic";
  /// Elevation of each beam in rad, ascending (row 0 = lowest beam). A table rather than
  /// (min, step) because HDL-64 and Ouster beams are not evenly spaced.
  std::vector<double> vertical_angles_rad;
  int columns = 1800;           ///< azimuth bins per revolution
  double min_range_m = 1.0;     ///< closer returns are the robot itself
  double max_range_m = 120.0;   ///< farther returns are dropped
  double scan_period_s = 0.1;   ///< one revolution
  double mount_height_m = 0.0;  ///< above the ground, for the simulator and sanity checks

  int rows() const { return static_cast<int>(vertical_angles_rad.size()); }
};

}  // namespace legofn
