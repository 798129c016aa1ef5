#include "legofn/frontend/range_image.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "legofn/core/error.hpp"

namespace legofn {

namespace {

/// Nearest beam of the table by elevation, without trigonometry per point: the elevation is
/// known through its sine z / range, and the sines of the midpoints between adjacent beams split
/// [-1, 1] into one interval per beam (sine is monotonic on [-90, 90] deg).
class BeamLookup {
 public:
  BeamLookup(const std::vector<double>& table, double tolerance_rad)
      : sin_low_(std::sin(table.front() - tolerance_rad)),
        sin_high_(std::sin(table.back() + tolerance_rad)) {
    for (std::size_t i = 0; i + 1 < table.size(); ++i)
      sin_mid_.push_back(std::sin(0.5 * (table[i] + table[i + 1])));
  }
  /// Row of the beam nearest to the elevation with this sine, -1 outside the field of view.
  int row(double sin_elevation) const {
    if (sin_elevation < sin_low_ || sin_elevation > sin_high_) return -1;
    return static_cast<int>(std::upper_bound(sin_mid_.begin(), sin_mid_.end(), sin_elevation) -
                            sin_mid_.begin());
  }

 private:
  double sin_low_, sin_high_;
  std::vector<double> sin_mid_;
};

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
  const BeamLookup beams(sensor.vertical_angles_rad, config.elevation_tolerance_rad);

  // Each point's pixel is independent of the others (the costly part: atan2 per point), so
  // they are found in parallel; the pixels are then filled in point order, as one loop would.
  constexpr int kDropped = -1, kBadRing = -2;
  std::vector<int> pixel_of(n);
  std::vector<double> range_of(n);
  const auto count = static_cast<std::ptrdiff_t>(n);
#pragma omp parallel for schedule(static) if (count > 16384)
  for (std::ptrdiff_t k = 0; k < count; ++k) {
    const auto i = static_cast<std::size_t>(k);
    const Vec3& p = scan.points[i];
    const double range = p.norm();
    range_of[i] = range;
    pixel_of[i] = kDropped;
    if (!std::isfinite(range) || range < sensor.min_range_m || range > sensor.max_range_m) continue;
    int row;
    if (!scan.ring.empty()) {
      row = scan.ring[i];
      if (row < 0 || row >= image.rows) {
        pixel_of[i] = kBadRing;
        continue;
      }
    } else {
      row = beams.row(p.z() / range);
      if (row < 0) continue;
    }
    // Single precision is ample for the azimuth (1e-7 rad against bins of 1e-3) and faster.
    const float azimuth = std::atan2(static_cast<float>(p.y()), static_cast<float>(p.x()));
    int col = static_cast<int>((azimuth + M_PI) * cols_per_rad);
    col = std::clamp(col, 0, image.cols - 1);  // azimuth == pi exactly
    pixel_of[i] = image.pixel(row, col);
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (pixel_of[i] == kBadRing)
      throw InvalidInput("scan: ring " + std::to_string(scan.ring[i]) + " outside the " +
                         std::to_string(image.rows) + " beams of sensor '" + sensor.name + "'");
    if (pixel_of[i] == kDropped) {
      ++image.num_dropped_invalid;
      continue;
    }
    const auto px = static_cast<std::size_t>(pixel_of[i]);
    if (image.point_index[px] >= 0 && image.range_m[px] <= range_of[i]) continue;
    image.point_index[px] = static_cast<int>(i);
    image.range_m[px] = static_cast<float>(range_of[i]);
  }
  return image;
}

}  // namespace legofn
