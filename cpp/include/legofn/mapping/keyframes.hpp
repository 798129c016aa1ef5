#pragma once

#include <vector>

#include "legofn/core/types.hpp"
#include "legofn/frontend/features.hpp"

namespace legofn {

/// When a scan becomes a keyframe and how much of it is kept (stage 6).
struct KeyframeConfig {
  /// Travelled since the last keyframe. Between porous crowns the sub-map's canopy is laid
  /// down from the keyframes' viewpoints, and a scan's match pulls it towards the newest
  /// keyframe's view, the more the farther it has gone from it: a straight 29 m drive between
  /// tree rows (rs16, seeds 0-2) is 0.17 / 0.31 / 0.22 % short with 1 m, and 0.05 / 0.01 /
  /// 0.08 % long with 0.5 m; on the accuracy test's cuts (3 scenes x 3 seeds) fn's ATE fell on
  /// 8 of 9, by 15 % on average, for ~13 % more CPU. LeGO-LOAM's own is 0.3 m.
  double distance_m = 0.5;
  double angle_rad = 0.2;     ///< or turned since the last keyframe
  double edge_voxel_m = 0.2;  ///< edge cloud downsampling (LeGO-LOAM's corner leaf size)
  double surf_voxel_m = 0.4;  ///< planar cloud downsampling (LeGO-LOAM's surface leaf size)
  double loop_voxel_m = 0.4;  ///< segmented cloud kept for loop registration; <= 0: not kept
  /// Budget of the scan's edge / planar points matched against the sub-map: past it the voxel
  /// above grows until they fit (<= 0: no cap). Mapping's time is linear in these points, and a
  /// 64-beam sweep brings ~6x a 16-beam one's (hdl64 town: ~3100 edge, ~7900 planar after the
  /// voxels; rs16 orchard: ~400, ~1600), so the caps leave 16 beams as they were and give
  /// denser sensors a coarser, evenly spread selection. The sub-map keeps the voxels above.
  int scan_max_edge_points = 1500;
  int scan_max_surf_points = 3000;
};

/// A scan kept for the map and loop closure. Clouds are downsampled, in the keyframe's LiDAR
/// frame, so that correcting T_world_lidar moves them without touching the points.
struct Keyframe {
  int scan_index = 0;  ///< index of the input scan it was made from
  double timestamp_s = 0.0;
  Pose T_world_lidar = Pose::Identity();  ///< latest optimised estimate
  PointCloud edge;
  PointCloud surf;
  PointCloud loop_cloud;  ///< ground + clusters, for loop registration
  /// Some sweep since the previous keyframe had its heading from the motion model rather than
  /// the sub-map (MappingResult::heading_information under MappingConfig::prior_eigenvalue):
  /// a turn there may have gone unmeasured, so loop closure may put a heading correction here.
  bool heading_weak = false;
};

/// True when the motion since the last keyframe exceeds the distance or angle threshold.
bool is_new_keyframe(const Pose& T_keyframe_lidar, const KeyframeConfig& config);

/// The downsampled clouds a scan contributes to the map (edge_less_sharp, planar_less_flat) and
/// to loop registration (segmented).
Keyframe make_keyframe(const ScanFeatures& features, int scan_index, double timestamp_s,
                       const Pose& T_world_lidar, const KeyframeConfig& config);

/// Which of a keyframe's clouds to merge.
enum class KeyframeCloud { kEdge, kSurf, kLoop, kAll };

/// Merges keyframes [first, last] (clamped to the valid range) into the frame `T_frame_world`
/// maps world points to, then voxel-downsamples (voxel_m <= 0: no downsampling).
PointCloud merge_keyframes(const std::vector<Keyframe>& keyframes, int first, int last,
                           KeyframeCloud which, const Pose& T_frame_world, double voxel_m);

}  // namespace legofn
