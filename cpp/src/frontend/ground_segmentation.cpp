#include "legofn/frontend/ground_segmentation.hpp"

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

  // |atan2(dz, horizontal) - pitch| <= max_slope without trigonometry per pair.
  const double tan_low = std::tan(config.sensor_pitch_rad - config.max_slope_rad);
  const double tan_high = std::tan(config.sensor_pitch_rad + config.max_slope_rad);
  auto is_flat = [&](int lower, int upper) {
    const Vec3 d = points[static_cast<std::size_t>(image.point_index[upper])] -
                   points[static_cast<std::size_t>(image.point_index[lower])];
    const double horizontal = std::sqrt(d.x() * d.x() + d.y() * d.y());
    return d.z() >= tan_low * horizontal && d.z() <= tan_high * horizontal;
  };
  // Filled rows of one column up to one past the ground rows, and the flatness of each pair of
  // consecutive ones (only when they are at most max_row_gap empty rows apart).
  std::vector<int> filled;
  std::vector<char> pair_flat;
  for (int c = 0; c < image.cols; ++c) {
    filled.clear();
    for (int r = 0; r < image.rows && r <= ground_rows + config.max_row_gap; ++r)
      if (!image.empty(image.pixel(r, c))) filled.push_back(r);
    pair_flat.assign(filled.size(), 0);  // pair_flat[i]: filled[i] with filled[i + 1]
    for (std::size_t i = 0; i + 1 < filled.size(); ++i)
      pair_flat[i] = filled[i + 1] - filled[i] <= 1 + config.max_row_gap &&
                     is_flat(image.pixel(filled[i], c), image.pixel(filled[i + 1], c));
    for (std::size_t i = 0; i < filled.size() && filled[i] < ground_rows; ++i) {
      const bool has_below = i > 0 && filled[i] - filled[i - 1] <= 1 + config.max_row_gap;
      const bool has_above =
          i + 1 < filled.size() && filled[i + 1] - filled[i] <= 1 + config.max_row_gap;
      if ((has_below || has_above) && (!has_below || pair_flat[i - 1]) &&
          (!has_above || pair_flat[i]))
        labels[static_cast<std::size_t>(image.pixel(filled[i], c))] = ground;
    }
  }
  return labels;
}

}  // namespace legofn
