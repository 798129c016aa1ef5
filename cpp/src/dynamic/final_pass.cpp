#include "legofn/dynamic/final_pass.hpp"

#include <cmath>

#include "legofn/core/error.hpp"
#include "legofn/util/kdtree.hpp"
#include "legofn/util/voxel_grid.hpp"

namespace legofn {

KeyframeBeams make_beams(const RangeLookup& ranges, const PointCloud& scan_lidar,
                         const DynamicRemovalConfig& config) {
  KeyframeBeams beams;
  const auto to_float = [](const PointCloud& cloud) {
    std::vector<Eigen::Vector3f> out;
    out.reserve(cloud.size());
    for (const Vec3& p : cloud) out.push_back(p.cast<float>());
    return out;
  };
  // One beam per voxel of returns: the free space a beam carves is about a voxel wide, so
  // thinner beams would trace the same voxels again.
  beams.returns_lidar = to_float(voxel_downsample(scan_lidar, config.free_space_ray_voxel_m));
  // Every second column: at no_return_ray_m neighbouring columns are closer together than a
  // voxel only within ~10 m, beyond that the sky's free space is sampled sparsely anyway.
  beams.no_return_lidar =
      to_float(ranges.no_return_points(config.no_return_ray_m, config.no_return_window_columns, 2));
  return beams;
}

void insert_beams(FreeSpaceMap& free_space, const KeyframeBeams& beams, const Pose& T_world_lidar,
                  int stamp) {
  PointCloud returns_world, no_return_world;
  returns_world.reserve(beams.returns_lidar.size());
  no_return_world.reserve(beams.no_return_lidar.size());
  for (const auto& p : beams.returns_lidar)
    returns_world.push_back(T_world_lidar * p.cast<double>());
  for (const auto& p : beams.no_return_lidar)
    no_return_world.push_back(T_world_lidar * p.cast<double>());
  free_space.insert(T_world_lidar.translation(), returns_world, no_return_world, stamp);
}

KeyframeClusters make_clusters(const PointCloud& segmented, const std::vector<int>& labels,
                               const DynamicRemovalConfig& config) {
  KeyframeClusters out;
  if (labels.size() != segmented.size()) return out;
  std::size_t clustered = 0;
  for (const int label : labels) clustered += label > 0;
  const std::size_t cap =
      config.final_max_points > 0 ? static_cast<std::size_t>(config.final_max_points) : clustered;
  const std::size_t stride = clustered > cap ? (clustered + cap - 1) / cap : 1;
  std::size_t k = 0;
  for (std::size_t i = 0; i < segmented.size(); ++i) {
    if (labels[i] <= 0 || k++ % stride != 0) continue;
    out.points_lidar.push_back(segmented[i]);
    out.labels.push_back(labels[i]);
  }
  return out;
}

std::vector<PointCloud> final_pass(const std::vector<KeyframeBeams>& beams,
                                   const std::vector<KeyframeClusters>& clusters,
                                   const std::vector<Pose>& T_world_lidar,
                                   const DynamicRemovalConfig& config,
                                   const std::vector<KeyframeBeams>& between_beams,
                                   const std::vector<Pose>& T_world_between) {
  if (beams.size() != T_world_lidar.size() || clusters.size() != T_world_lidar.size())
    throw InvalidInput("final pass: one beam set, cluster set and pose per keyframe is needed");
  if (between_beams.size() != T_world_between.size())
    throw InvalidInput("final pass: one pose per scan between keyframes is needed");
  FreeSpaceMap free_space(config.free_space_voxel_m, config.free_space_hit_margin_m,
                          config.free_space_hit_inflation_voxels, config.free_space_max_range_m);
  for (std::size_t k = 0; k < beams.size(); ++k)
    insert_beams(free_space, beams[k], T_world_lidar[k], static_cast<int>(k));
  // Stamps only bound online queries: the final pass takes all evidence.
  for (std::size_t k = 0; k < between_beams.size(); ++k)
    insert_beams(free_space, between_beams[k], T_world_between[k], 0);
  std::vector<PointCloud> removed(clusters.size());
  for (std::size_t k = 0; k < clusters.size(); ++k) {
    PointCloud world;
    world.reserve(clusters[k].points_lidar.size());
    for (const Vec3& p : clusters[k].points_lidar) world.push_back(T_world_lidar[k] * p);
    const std::vector<bool> dynamic = find_dynamic_in_free_space(
        world, clusters[k].labels, free_space, config.min_cluster_points,
        config.final_min_free_ratio, config.free_space_neighbours, config.final_min_passed_per_hit);
    for (std::size_t i = 0; i < dynamic.size(); ++i)
      if (dynamic[i]) removed[k].push_back(clusters[k].points_lidar[i]);
  }
  return removed;
}

PointCloud without_near(const PointCloud& cloud, const PointCloud& removed, double radius_m) {
  if (removed.empty()) return cloud;
  const KdTree tree(removed);
  const double bound = std::nextafter(radius_m * radius_m, HUGE_VAL);
  PointCloud out;
  out.reserve(cloud.size());
  for (const Vec3& p : cloud) {
    std::size_t nn;
    double d2;
    if (tree.knn_within(p, 1, bound, &nn, &d2) == 1) continue;
    out.push_back(p);
  }
  return out;
}

}  // namespace legofn
