#include "legofn/pipeline/submap_builder.hpp"

#include <algorithm>
#include <chrono>

#include "legofn/core/error.hpp"
#include "util/parallel.hpp"

namespace legofn {

SubMapBuilder::SubMapBuilder(const SensorModel& sensor, const MappingConfig& mapping,
                             const DynamicRemovalConfig& dynamic_removal)
    : sensor_(sensor),
      mapping_(mapping),
      dynamic_removal_(dynamic_removal),
      free_space_(std::max(dynamic_removal.free_space_voxel_m, 1e-3),
                  std::max(dynamic_removal.free_space_hit_margin_m, 0.0),
                  std::max(dynamic_removal.free_space_hit_inflation_voxels, 0),
                  std::max(dynamic_removal.free_space_max_range_m, 1e-3)) {}

void SubMapBuilder::start(const KeyframeStore& keyframes, PointCloud scan_lidar,
                          const Pose& T_world_lidar, int stamp, int forget_before) {
  if (next_.valid()) throw InvalidInput("sub-map builder: a build is already in flight");
  const bool dynamic_removal = dynamic_removal_.enabled;
  // The sub-map's keyframes and the one before them (SubMapWindow tells a corrected window by
  // its poses), and the support map's.
  const int count = std::max(mapping_.submap_keyframes + 1,
                             dynamic_removal ? dynamic_removal_.submap_keyframes : 0);
  next_ = detail::run_beside([this, dynamic_removal, snapshot = keyframes.latest(count),
                              view_lidar = std::move(scan_lidar), T_world_lidar, stamp,
                              forget_before] {
    LocalMaps maps;
    maps.submap = window_.update(snapshot, mapping_);
    if (dynamic_removal) {
      const int last = snapshot.last();
      const int first = last - dynamic_removal_.submap_keyframes + 1;
      maps.support = std::make_unique<KdTree>(
          merge_keyframes(snapshot.keyframes, first - snapshot.first, last - snapshot.first,
                          KeyframeCloud::kLoop, Pose::Identity(), 0.0));
      maps.view.emplace(PreviousView{RangeLookup(sensor_, view_lidar), T_world_lidar});
      const auto t0 = std::chrono::steady_clock::now();
      maps.beams = make_beams(maps.view->ranges, view_lidar, dynamic_removal_);
      if (dynamic_removal_.free_space_voxels) {
        // Every 20 keyframes: the evidence the next queries may no longer use goes.
        if (stamp % 20 == 0) free_space_.forget_before(forget_before);
        insert_beams(free_space_, *maps.beams, T_world_lidar, stamp);
      }
      maps.free_space_ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }
    return maps;
  });
}

std::optional<LocalMaps> SubMapBuilder::take() {
  if (!next_.valid()) return std::nullopt;
  return next_.get();
}

}  // namespace legofn
