#include "legofn/dynamic/dynamic_removal.hpp"

#include <algorithm>
#include <cmath>

#include "legofn/core/error.hpp"

namespace legofn {

RangeLookup::RangeLookup(const SensorModel& sensor, const PointCloud& points_lidar)
    : angles_rad_(sensor.vertical_angles_rad),
      columns_(sensor.columns),
      range_(static_cast<std::size_t>(sensor.rows()) * static_cast<std::size_t>(sensor.columns),
             -1.0f) {
  if (sensor.rows() < 2 || sensor.columns < 1) {
    throw InvalidInput("dynamic removal: the sensor model needs >= 2 beams and >= 1 column");
  }
  for (const Vec3& p : points_lidar) {
    int row, col;
    if (!pixel(p, row, col)) continue;
    float& r = range_[static_cast<std::size_t>(row) * columns_ + col];
    const double d_m = p.norm();
    if (d_m < sensor.min_range_m || d_m > sensor.max_range_m) continue;
    const float d = static_cast<float>(d_m);
    // Keep the nearest return: a pixel is only "seen through" if even its nearest hit is behind.
    if (r < 0.0f || d < r) r = d;
  }
}

bool RangeLookup::pixel(const Vec3& p, int& row, int& col) const {
  const double d = p.norm();
  if (!(d > 1e-3) || !std::isfinite(d)) return false;
  const auto& angles = angles_rad_;
  const double elevation = std::asin(std::clamp(p.z() / d, -1.0, 1.0));
  auto it = std::lower_bound(angles.begin(), angles.end(), elevation);
  int r = static_cast<int>(it - angles.begin());
  if (r == static_cast<int>(angles.size()) ||
      (r > 0 && elevation - angles[r - 1] < angles[r] - elevation)) {
    --r;
  }
  // Outside the vertical field of view by more than half a beam spacing: no pixel.
  const double half_gap = 0.5 * (angles.back() - angles.front()) / (angles.size() - 1);
  if (std::abs(elevation - angles[r]) > 1.5 * half_gap) return false;
  const double azimuth = std::atan2(p.y(), p.x()) + M_PI;
  col = std::min(static_cast<int>(azimuth / (2.0 * M_PI) * columns_), columns_ - 1);
  row = r;
  return true;
}

double RangeLookup::range_along(const Vec3& p) const {
  int row, col;
  if (!pixel(p, row, col)) return -1.0;
  return range_[static_cast<std::size_t>(row) * columns_ + col];
}

bool RangeLookup::seen_through(const Vec3& p, double margin_m, int window_columns,
                               double max_no_return_m) const {
  int row, col;
  if (!pixel(p, row, col)) return false;
  const double beyond_m = p.norm() + margin_m;
  const float* ranges = &range_[static_cast<std::size_t>(row) * columns_];
  if (ranges[col] >= 0.0f) return ranges[col] > beyond_m;
  if (p.norm() > max_no_return_m) return false;
  for (int dc = -window_columns; dc <= window_columns; ++dc) {
    const float r = ranges[(col + dc + columns_) % columns_];
    if (r >= 0.0f && r <= beyond_m) return false;
  }
  return true;
}

PointCloud RangeLookup::no_return_points(double range_m, int window_columns,
                                         int column_stride) const {
  PointCloud out;
  if (!(range_m > 0.0)) return out;
  const int rows = static_cast<int>(angles_rad_.size());
  for (int row = 0; row < rows; ++row) {
    const float* ranges = &range_[static_cast<std::size_t>(row) * columns_];
    const double ce = std::cos(angles_rad_[row]), se = std::sin(angles_rad_[row]);
    for (int col = 0; col < columns_; col += std::max(1, column_stride)) {
      bool empty = true;
      for (int dc = -window_columns; dc <= window_columns && empty; ++dc)
        empty = ranges[(col + dc + columns_) % columns_] < 0.0f;
      if (!empty) continue;
      // The inverse of pixel(): azimuth = atan2(y, x) + pi over the column's centre.
      const double azimuth = (col + 0.5) / columns_ * 2.0 * M_PI - M_PI;
      out.emplace_back(range_m * ce * std::cos(azimuth), range_m * ce * std::sin(azimuth),
                       range_m * se);
    }
  }
  return out;
}

DynamicObjectFilter::DynamicObjectFilter(const SensorModel& sensor,
                                         const DynamicRemovalConfig& config)
    : sensor_(sensor), config_(config) {
  if (config_.no_return_window_columns < 0 || config_.no_return_max_range_m < 0.0)
    throw InvalidInput(
        "dynamic removal: no_return_window_columns and no_return_max_range_m must be >= 0");
}

std::vector<bool> DynamicObjectFilter::find_dynamic(
    const PointCloud& points_lidar, const std::vector<int>& labels, const Pose& T_world_lidar,
    const KdTree* submap_world_tree, const std::vector<PreviousView>& previous,
    const FreeSpaceMap* free_space, int min_stamp) const {
  if (labels.size() != points_lidar.size()) {
    throw InvalidInput("dynamic removal: one label per point is needed");
  }
  std::vector<bool> dynamic(points_lidar.size(), false);
  if (!config_.enabled || (previous.empty() && !free_space)) return dynamic;

  std::vector<Pose> T_previous_lidar;
  for (const PreviousView& view : previous)
    T_previous_lidar.push_back(view.T_world_lidar.inverse() * T_world_lidar);
  int max_label = 0;
  for (const int label : labels) max_label = std::max(max_label, label);
  std::vector<int> cluster_points(static_cast<std::size_t>(max_label) + 1, 0);
  for (const int label : labels)
    if (label > 0) ++cluster_points[static_cast<std::size_t>(label)];

  // A cluster is dynamic when supported <= max_support_ratio * points and seen_through >=
  // min_free_ratio * points, or (supported) in free voxels >= strong_free_ratio * points. Both
  // votes stop counting once the verdict is certain (a partial count past the bound is a lower
  // bound past it), so the verdicts are those of full counts, in any order and with any thread
  // count: the support test rules out most static clusters after a third of their points, and only
  // the remaining candidates pay for the free-space test through every earlier view (most of this
  // stage's time when it ran on every point).
  const auto n = static_cast<std::ptrdiff_t>(points_lidar.size());
  // Inclusive bound: a point exactly at support_radius_m is support.
  const double support_sq =
      std::nextafter(config_.support_radius_m * config_.support_radius_m, HUGE_VAL);
  const bool with_support = submap_world_tree && submap_world_tree->size() > 0;
  std::vector<int> supported(cluster_points.size(), 0), seen(cluster_points.size(), 0);
  auto count = [&](auto&& counts, auto&& done, auto&& vote) {
#pragma omp parallel
    {
      std::vector<int> local(cluster_points.size(), 0);
#pragma omp for schedule(dynamic, 512)
      for (std::ptrdiff_t k = 0; k < n; ++k) {
        const auto i = static_cast<std::size_t>(k);
        const int label = labels[i];
        if (label <= 0 ||
            cluster_points[static_cast<std::size_t>(label)] < config_.min_cluster_points)
          continue;
        int& c = local[static_cast<std::size_t>(label)];
        if (!done(label, c) && vote(i)) ++c;
      }
#pragma omp critical
      for (std::size_t l = 0; l < local.size(); ++l) counts[l] += local[l];
    }
  };
  const auto past_support = [&](int label, int c) {
    return static_cast<double>(c) / cluster_points[static_cast<std::size_t>(label)] >
           config_.max_support_ratio;
  };
  if (with_support) {
    count(supported, past_support, [&](std::size_t i) {
      std::size_t nn;
      double d2;
      return submap_world_tree->knn_within(T_world_lidar * points_lidar[i], 1, support_sq, &nn,
                                           &d2) == 1;
    });
  }
  const auto share = [&](int label, int c) {
    return static_cast<double>(c) / cluster_points[static_cast<std::size_t>(label)];
  };
  const auto in_free_voxels = [&](std::size_t i) {
    return free_space && free_space->seen_through(T_world_lidar * points_lidar[i], min_stamp,
                                                  config_.free_space_neighbours);
  };
  // Without support: the voxels or one of the latest range images.
  count(
      seen,
      [&](int label, int c) {
        return past_support(label, supported[static_cast<std::size_t>(label)]) ||
               share(label, c) >= config_.min_free_ratio;
      },
      [&](std::size_t i) {
        if (in_free_voxels(i)) return true;
        for (std::size_t k = 0; k < previous.size(); ++k)
          if (previous[k].ranges.seen_through(
                  T_previous_lidar[k] * points_lidar[i], config_.see_through_margin_m,
                  config_.no_return_window_columns, config_.no_return_max_range_m))
            return true;
        return false;
      });
  // With support, only the voxels (eroded, sparing their scans' hits): a range image sees
  // through a trunk's top or a crown's edge by one beam (simulated trunks were removed so).
  std::vector<int> seen_voxels(cluster_points.size(), 0);
  if (free_space) {
    count(
        seen_voxels,
        [&](int label, int c) {
          return !past_support(label, supported[static_cast<std::size_t>(label)]) ||
                 share(label, c) >= config_.strong_free_ratio;
        },
        in_free_voxels);
  }
  for (std::size_t i = 0; i < points_lidar.size(); ++i) {
    const int label = labels[i];
    if (label <= 0) continue;
    const auto l = static_cast<std::size_t>(label);
    if (cluster_points[l] < config_.min_cluster_points) continue;
    const double support = static_cast<double>(supported[l]) / cluster_points[l];
    const double free = static_cast<double>(seen[l]) / cluster_points[l];
    const double free_voxels = static_cast<double>(seen_voxels[l]) / cluster_points[l];
    dynamic[i] = support <= config_.max_support_ratio ? free >= config_.min_free_ratio
                                                      : free_voxels >= config_.strong_free_ratio;
  }
  return dynamic;
}

std::vector<bool> find_dynamic_in_free_space(const PointCloud& points_world,
                                             const std::vector<int>& labels,
                                             const FreeSpaceMap& free_space, int min_cluster_points,
                                             double min_free_ratio, bool neighbours,
                                             double min_passed_per_hit) {
  if (labels.size() != points_world.size())
    throw InvalidInput("dynamic removal: one label per point is needed");
  int max_label = 0;
  for (const int label : labels) max_label = std::max(max_label, label);
  std::vector<int> points(static_cast<std::size_t>(max_label) + 1, 0), seen(points.size(), 0);
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] <= 0) continue;
    const auto l = static_cast<std::size_t>(labels[i]);
    ++points[l];
    if (free_space.mostly_seen_through(points_world[i], neighbours, min_passed_per_hit)) ++seen[l];
  }
  std::vector<bool> dynamic(labels.size(), false);
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] <= 0) continue;
    const auto l = static_cast<std::size_t>(labels[i]);
    dynamic[i] = points[l] >= min_cluster_points && seen[l] >= min_free_ratio * points[l];
  }
  return dynamic;
}

namespace {

/// Keeps the points of `cloud` (and their rows) farther than radius_m from every removed point.
void drop_near(const KdTree& removed_tree, double radius_m, PointCloud& cloud,
               std::vector<int>& rows) {
  const bool with_rows = rows.size() == cloud.size();
  std::size_t kept = 0;
  const double bound = std::nextafter(radius_m * radius_m, HUGE_VAL);  // inclusive
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    std::size_t nn;
    double d2;
    if (removed_tree.knn_within(cloud[i], 1, bound, &nn, &d2) == 1) continue;
    cloud[kept] = cloud[i];
    if (with_rows) rows[kept] = rows[i];
    ++kept;
  }
  cloud.resize(kept);
  if (with_rows) rows.resize(kept);
}

}  // namespace

ScanFeatures remove_dynamic_points(const ScanFeatures& features,
                                   const std::vector<bool>& dynamic_segmented,
                                   double feature_radius_m, PointCloud& removed) {
  if (dynamic_segmented.size() != features.segmented.size()) {
    throw InvalidInput("dynamic removal: one flag per segmented point is needed");
  }
  removed.clear();
  ScanFeatures out = features;
  out.segmented.clear();
  out.segmented_label.clear();
  const bool with_labels = features.segmented_label.size() == features.segmented.size();
  for (std::size_t i = 0; i < features.segmented.size(); ++i) {
    if (dynamic_segmented[i]) {
      removed.push_back(features.segmented[i]);
      continue;
    }
    out.segmented.push_back(features.segmented[i]);
    if (with_labels) out.segmented_label.push_back(features.segmented_label[i]);
  }
  if (removed.empty()) return out;
  // Features are picked from the same segmented range image, so a moving object's edges and
  // surfaces lie on (or next to) its removed points.
  const KdTree tree(removed);
  drop_near(tree, feature_radius_m, out.edge_less_sharp, out.edge_less_sharp_row);
  drop_near(tree, feature_radius_m, out.planar_less_flat, out.planar_less_flat_row);
  return out;
}

}  // namespace legofn
