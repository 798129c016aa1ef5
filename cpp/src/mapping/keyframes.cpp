#include "legofn/mapping/keyframes.hpp"

#include <algorithm>
#include <cmath>

#include "legofn/util/voxel_grid.hpp"

namespace legofn {

bool is_new_keyframe(const Pose& T_keyframe_lidar, const KeyframeConfig& config) {
  const double angle_rad = Eigen::AngleAxisd(T_keyframe_lidar.rotation()).angle();
  return T_keyframe_lidar.translation().norm() >= config.distance_m ||
         std::abs(angle_rad) >= config.angle_rad;
}

Keyframe make_keyframe(const ScanFeatures& features, int scan_index, double timestamp_s,
                       const Pose& T_world_lidar, const KeyframeConfig& config) {
  Keyframe kf;
  kf.scan_index = scan_index;
  kf.timestamp_s = timestamp_s;
  kf.T_world_lidar = T_world_lidar;
  kf.edge = voxel_downsample(features.edge_less_sharp, config.edge_voxel_m);
  kf.surf = voxel_downsample(features.planar_less_flat, config.surf_voxel_m);
  if (config.loop_voxel_m > 0.0)
    kf.loop_cloud = voxel_downsample(features.segmented, config.loop_voxel_m);
  return kf;
}

PointCloud merge_keyframes(const std::vector<Keyframe>& keyframes, int first, int last,
                           KeyframeCloud which, const Pose& T_frame_world, double voxel_m) {
  first = std::max(first, 0);
  last = std::min(last, static_cast<int>(keyframes.size()) - 1);
  PointCloud merged;
  auto append = [&merged](const PointCloud& cloud, const Pose& T_frame_lidar) {
    for (const Vec3& p : cloud) merged.push_back(T_frame_lidar * p);
  };
  for (int i = first; i <= last; ++i) {
    const Keyframe& kf = keyframes[static_cast<size_t>(i)];
    const Pose T_frame_lidar = T_frame_world * kf.T_world_lidar;
    const bool all = which == KeyframeCloud::kAll;
    if (all || which == KeyframeCloud::kEdge) append(kf.edge, T_frame_lidar);
    if (all || which == KeyframeCloud::kSurf) append(kf.surf, T_frame_lidar);
    if (all || which == KeyframeCloud::kLoop) append(kf.loop_cloud, T_frame_lidar);
  }
  return voxel_downsample(merged, voxel_m);
}

}  // namespace legofn
