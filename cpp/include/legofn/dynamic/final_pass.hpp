#pragma once

#include <vector>

#include "legofn/core/sensor.hpp"
#include "legofn/core/types.hpp"
#include "legofn/dynamic/dynamic_removal.hpp"
#include "legofn/dynamic/free_space_map.hpp"

namespace legofn {

/// The beams of one keyframe's whole scan, in its (de-skewed) LiDAR frame: the returns thinned
/// to one per DynamicRemovalConfig::free_space_ray_voxel_m voxel and, along beams without a
/// return, points no_return_ray_m out.
/// Single precision (1e-5 m at 150 m, far below a voxel): every scan's beams stay in memory
/// until the final pass.
struct KeyframeBeams {
  std::vector<Eigen::Vector3f> returns_lidar;
  std::vector<Eigen::Vector3f> no_return_lidar;
};

KeyframeBeams make_beams(const RangeLookup& ranges, const PointCloud& scan_lidar,
                         const DynamicRemovalConfig& config);

/// Traces a keyframe's beams seen from T_world_lidar into the map, stamped `stamp`.
void insert_beams(FreeSpaceMap& free_space, const KeyframeBeams& beams, const Pose& T_world_lidar,
                  int stamp);

/// What the final pass judges of one keyframe: its clustered points kept by the online removal
/// (LiDAR frame, ground label 0, cluster ids > 0), thinned to final_max_points.
struct KeyframeClusters {
  PointCloud points_lidar;
  std::vector<int> labels;
};

KeyframeClusters make_clusters(const PointCloud& segmented, const std::vector<int>& labels,
                               const DynamicRemovalConfig& config);

/// The final pass over the whole run: the free space of every keyframe's beams at its final
/// pose (T_world_lidar[k]), and of the scans between keyframes (between_beams, seen from
/// T_world_between), judges every keyframe's clusters (find_dynamic_in_free_space).
/// Returns, per keyframe, its clustered points found dynamic (LiDAR frame).
std::vector<PointCloud> final_pass(const std::vector<KeyframeBeams>& beams,
                                   const std::vector<KeyframeClusters>& clusters,
                                   const std::vector<Pose>& T_world_lidar,
                                   const DynamicRemovalConfig& config,
                                   const std::vector<KeyframeBeams>& between_beams = {},
                                   const std::vector<Pose>& T_world_between = {});

/// The points of `cloud` farther than radius_m from every point of `removed` (inclusive bound:
/// a point exactly at radius_m goes): what a removed point may take with it is bounded by
/// radius_m.
PointCloud without_near(const PointCloud& cloud, const PointCloud& removed, double radius_m);

}  // namespace legofn
