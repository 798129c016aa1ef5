#include "legofn/frontend/clustering.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "legofn/core/error.hpp"
#include "legofn/frontend/features.hpp"

namespace legofn {

int cluster_range_image(const RangeImage& image, const SensorModel& sensor,
                        const ClusteringConfig& config, std::vector<int>& labels) {
  if (labels.size() != image.point_index.size())
    throw InvalidInput("clustering: " + std::to_string(labels.size()) + " labels for " +
                       std::to_string(image.point_index.size()) + " pixels");
  const int unlabelled = static_cast<int>(Label::kOutlier);
  // Temporary labels, gone on return: in the current search / in a dropped cluster (so that its
  // pixels do not seed another search).
  const int pending = -3, dropped = -4;
  const double tan_threshold = std::tan(config.angle_threshold_rad);
  // sin and cos of the angle between neighbouring beams: one value across columns, one per pair
  // of rows (the table need not be uniform).
  const double horizontal_rad = 2.0 * M_PI / image.cols;
  const double sin_h = std::sin(horizontal_rad), cos_h = std::cos(horizontal_rad);
  std::vector<double> sin_v(static_cast<std::size_t>(image.rows)), cos_v(sin_v.size());
  for (std::size_t r = 0; r + 1 < sin_v.size(); ++r) {
    const double a = sensor.vertical_angles_rad[r + 1] - sensor.vertical_angles_rad[r];
    sin_v[r] = std::sin(a);
    cos_v[r] = std::cos(a);
  }

  // Bogoslavskyi & Stachniss: with d1 >= d2 the ranges and alpha the angle between the beams,
  // beta = atan2(d2 sin(alpha), d1 - d2 cos(alpha)); a large beta means one smooth surface.
  auto same_object = [&](float r_a, float r_b, double sin_a, double cos_a) {
    const double d1 = std::max(r_a, r_b), d2 = std::min(r_a, r_b);
    const double num = d2 * sin_a, den = d1 - d2 * cos_a;
    return den <= 0.0 || num > tan_threshold * den;
  };

  std::vector<int> queue;
  std::vector<char> row_seen(static_cast<std::size_t>(image.rows));
  int next_id = 1;
  for (int start = 0; start < static_cast<int>(labels.size()); ++start) {
    if (labels[static_cast<std::size_t>(start)] != unlabelled) continue;
    queue.assign(1, start);
    labels[static_cast<std::size_t>(start)] = pending;
    std::fill(row_seen.begin(), row_seen.end(), 0);
    for (std::size_t head = 0; head < queue.size(); ++head) {
      const int px = queue[head];
      const int r = px / image.cols, c = px % image.cols;
      row_seen[static_cast<std::size_t>(r)] = 1;
      const float range = image.range_m[static_cast<std::size_t>(px)];
      const int neighbours[4][2] = {{r - 1, c}, {r + 1, c}, {r, c - 1}, {r, c + 1}};
      for (const auto& nb : neighbours) {
        const int nr = nb[0];
        if (nr < 0 || nr >= image.rows) continue;
        const int nc = (nb[1] + image.cols) % image.cols;
        const int npx = image.pixel(nr, nc);
        if (labels[static_cast<std::size_t>(npx)] != unlabelled) continue;
        const auto lower = static_cast<std::size_t>(std::min(r, nr));
        const bool across = nr == r;
        if (!same_object(range, image.range_m[static_cast<std::size_t>(npx)],
                         across ? sin_h : sin_v[lower], across ? cos_h : cos_v[lower]))
          continue;
        labels[static_cast<std::size_t>(npx)] = pending;
        queue.push_back(npx);
      }
    }
    const int size = static_cast<int>(queue.size());
    const int rows_spanned = static_cast<int>(std::count(row_seen.begin(), row_seen.end(), 1));
    const bool keep = size >= config.min_cluster_points ||
                      (config.vertical_span_exception && size >= config.span_min_points &&
                       rows_spanned >= config.span_min_rows);
    const int id = keep ? next_id++ : dropped;
    for (const int px : queue) labels[static_cast<std::size_t>(px)] = id;
  }
  for (int& l : labels)
    if (l == dropped) l = unlabelled;
  return next_id - 1;
}

}  // namespace legofn
