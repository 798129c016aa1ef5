#pragma once

#include <deque>
#include <memory>
#include <optional>
#include <vector>

#include "legofn/keyframes.hpp"
#include "legofn/mapping.hpp"
#include "legofn/voxel_grid.hpp"

namespace legofn {

/// The mapping sub-map (design stage 6) kept up to date keyframe by keyframe. It equals
/// SubMap::from_keyframes (the same voxels and centroids up to rounding, another point order),
/// but adding a keyframe costs that keyframe and the one leaving the window instead of merging
/// and downsampling all submap_keyframes of them again; a correction of any pose in the window
/// (a closed loop) rebuilds it from the corrected poses.
class SubMapWindow {
 public:
  /// The sub-map of the latest config.submap_keyframes keyframes.
  std::unique_ptr<SubMap> update(const std::vector<Keyframe>& keyframes,
                                 const MappingConfig& config);

 private:
  /// A keyframe in the window, with its clouds in the world frame as they were added.
  struct Member {
    int index = 0;
    Pose T_world_lidar = Pose::Identity();
    PointCloud edge_world, surf_world;
  };
  void reset(const MappingConfig& config);

  std::deque<Member> members_;  // ascending index
  std::optional<VoxelMap> edge_, surf_;
};

}  // namespace legofn
