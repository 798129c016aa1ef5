#pragma once

#include <deque>
#include <memory>
#include <optional>
#include <vector>

#include "legofn/mapping/keyframe_store.hpp"
#include "legofn/mapping/keyframes.hpp"
#include "legofn/mapping/mapping.hpp"
#include "legofn/util/voxel_grid.hpp"

namespace legofn {

/// The mapping sub-map (stage 6) kept up to date keyframe by keyframe. It equals
/// SubMap::from_keyframes (the same voxels and centroids up to rounding, another point order),
/// but adding a keyframe costs that keyframe and the one leaving the window instead of merging
/// and downsampling all submap_keyframes of them again; a correction of any pose in the window
/// (a closed loop) rebuilds it from the corrected poses.
class SubMapWindow {
 public:
  /// The sub-map of the latest config.submap_keyframes keyframes of the window, which must hold
  /// them and the one before (whose pose tells whether the window was corrected).
  std::unique_ptr<SubMap> update(const KeyframeWindow& window, const MappingConfig& config);
  /// The same over every keyframe of a run.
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
