#include "legofn/ground_segmentation.hpp"

#include <cmath>

namespace legofn {

std::vector<int> segment_ground(const RangeImage& image, const PointCloud& points,
                                const SensorModel& sensor, const GroundSegmentationConfig& config) {
  std::vector<int> labels(image.point_index.size(), static_cast<int>(Label::kEmpty));
  for (std::size_t px = 0; px < labels.size(); ++px)
    if (image.point_index[px] >= 0) labels[px] = static_cast<int>(Label::kOutlier);

  int ground_rows = 0;
  while (ground_rows < image.rows &&
         sensor.vertical_angles_rad[static_cast<std::size_t>(ground_rows)] <=
             config.max_beam_elevation_rad)
    ++ground_rows;
  const int ground = static_cast<int>(Label::kGround);

  auto is_flat = [&](int lower, int upper) {
    const Vec3 d = points[static_cast<std::size_t>(image.point_index[upper])] -
                   points[static_cast<std::size_t>(image.point_index[lower])];
    const double slope = std::atan2(d.z(), std::hypot(d.x(), d.y()));
    return std::abs(slope - config.sensor_pitch_rad) <= config.max_slope_rad;
  };
  // Next filled pixel of the column in direction step (+1 up, -1 down) within the gap, or -1.
  auto next_filled = [&](int r, int c, int step) {
    for (int k = 1; k <= 1 + config.max_row_gap; ++k) {
      const int rr = r + step * k;
      if (rr < 0 || rr >= image.rows) return -1;
      if (!image.empty(image.pixel(rr, c))) return image.pixel(rr, c);
    }
    return -1;
  };
  for (int c = 0; c < image.cols; ++c) {
    for (int r = 0; r < ground_rows; ++r) {
      const int px = image.pixel(r, c);
      if (image.empty(px)) continue;
      const int below = next_filled(r, c, -1), above = next_filled(r, c, +1);
      if ((below >= 0 || above >= 0) && (below < 0 || is_flat(below, px)) &&
          (above < 0 || is_flat(px, above)))
        labels[static_cast<std::size_t>(px)] = ground;
    }
  }
  return labels;
}

}  // namespace legofn
