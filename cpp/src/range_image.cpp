#include "legofn/range_image.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "legofn/error.hpp"

namespace legofn {

namespace {

/// Index of the table entry nearest to elevation_rad, or -1 when it lies outside the table by
/// more than the tolerance. The table is ascending, so a binary search suffices.
int nearest_row(const std::vector<double>& table, double elevation_rad, double tolerance_rad) {
  if (elevation_rad < table.front() - tolerance_rad || elevation_rad > table.back() + tolerance_rad)
    return -1;
  const auto it = std::lower_bound(table.begin(), table.end(), elevation_rad);
  if (it == table.begin()) return 0;
  if (it == table.end()) return static_cast<int>(table.size()) - 1;
  const auto below = it - 1;
  const bool take_below = elevation_rad - *below < *it - elevation_rad;
  return static_cast<int>((take_below ? below : it) - table.begin());
}

}  // namespace

void validate_sensor_model(const SensorModel& sensor) {
  const auto& table = sensor.vertical_angles_rad;
  if (table.size() < 2)
    throw InvalidInput("sensor '" + sensor.name + "': needs at least 2 vertical angles, got " +
                       std::to_string(table.size()));
  for (std::size_t i = 1; i < table.size(); ++i)
    if (!(table[i] > table[i - 1]))
      throw InvalidInput("sensor '" + sensor.name +
                         "': vertical angles must be strictly ascending (row 0 = lowest beam)");
  if (sensor.columns < 2) throw InvalidInput("sensor '" + sensor.name + "': columns must be >= 2");
  if (!(sensor.min_range_m >= 0.0 && sensor.max_range_m > sensor.min_range_m))
    throw InvalidInput("sensor '" + sensor.name + "': need 0 <= min_range_m < max_range_m");
}

RangeImage project_to_range_image(const Scan& scan, const SensorModel& sensor,
                                  const RangeImageConfig& config) {
  validate_sensor_model(sensor);
  const std::size_t n = scan.points.size();
  if (!scan.ring.empty() && scan.ring.size() != n)
    throw InvalidInput("scan: ring has " + std::to_string(scan.ring.size()) + " entries for " +
                       std::to_string(n) + " points");
  if (!scan.time.empty() && scan.time.size() != n)
    throw InvalidInput("scan: time has " + std::to_string(scan.time.size()) + " entries for " +
                       std::to_string(n) + " points");

  RangeImage image;
  image.rows = sensor.rows();
  image.cols = sensor.columns;
  const std::size_t pixels = static_cast<std::size_t>(image.rows) * image.cols;
  image.range_m.assign(pixels, 0.0f);
  image.point_index.assign(pixels, -1);
  const double cols_per_rad = image.cols / (2.0 * M_PI);

  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& p = scan.points[i];
    const double range = p.norm();
    if (!std::isfinite(range) || range < sensor.min_range_m || range > sensor.max_range_m) {
      ++image.num_dropped_invalid;
      continue;
    }
    int row;
    if (!scan.ring.empty()) {
      row = scan.ring[i];
      if (row < 0 || row >= image.rows)
        throw InvalidInput("scan: ring " + std::to_string(row) + " outside the " +
                           std::to_string(image.rows) + " beams of sensor '" + sensor.name + "'");
    } else {
      const double elevation = std::atan2(p.z(), std::hypot(p.x(), p.y()));
      row = nearest_row(sensor.vertical_angles_rad, elevation, config.elevation_tolerance_rad);
      if (row < 0) {
        ++image.num_dropped_invalid;
        continue;
      }
    }
    int col = static_cast<int>((std::atan2(p.y(), p.x()) + M_PI) * cols_per_rad);
    col = std::clamp(col, 0, image.cols - 1);  // azimuth == pi exactly
    const auto px = static_cast<std::size_t>(image.pixel(row, col));
    if (image.point_index[px] >= 0 && image.range_m[px] <= range) continue;
    image.point_index[px] = static_cast<int>(i);
    image.range_m[px] = static_cast<float>(range);
  }
  return image;
}

}  // namespace legofn
