#pragma once

#include <future>
#include <memory>
#include <optional>

#include "legofn/core/sensor.hpp"
#include "legofn/core/types.hpp"
#include "legofn/dynamic/dynamic_removal.hpp"
#include "legofn/dynamic/final_pass.hpp"
#include "legofn/dynamic/free_space_map.hpp"
#include "legofn/mapping/keyframe_store.hpp"
#include "legofn/mapping/mapping.hpp"
#include "legofn/mapping/submap_window.hpp"
#include "legofn/util/kdtree.hpp"

namespace legofn {

/// What the scans after a keyframe match against: the mapping sub-map (stage 6) and, with
/// dynamic-object removal (paper step 2), the next keyframe's support map and the newest view.
struct LocalMaps {
  std::unique_ptr<SubMap> submap;
  std::unique_ptr<KdTree> support;   ///< loop clouds of the latest keyframes; null without removal
  std::optional<PreviousView> view;  ///< the new keyframe's range image, with removal
  /// The new keyframe's beams (with removal), already traced into free_space().
  std::optional<KeyframeBeams> beams;
  double free_space_ms = 0.0;  ///< time the build spent tracing them
};

/// Builds the LocalMaps of a new keyframe from a snapshot of the latest keyframes, on another
/// thread while the next scan goes through the front end and odometry (they leave most of a
/// second core idle); the next scan's mapping step collects them. The build reads only the
/// snapshot and this builder's own incremental sub-map, never the store, so the store can
/// change meanwhile.
class SubMapBuilder {
 public:
  SubMapBuilder(const SensorModel& sensor, const MappingConfig& mapping,
                const DynamicRemovalConfig& dynamic_removal);
  SubMapBuilder(const SubMapBuilder&) = delete;
  SubMapBuilder& operator=(const SubMapBuilder&) = delete;

  /// Starts the build for the store's newest keyframe. scan_lidar: that keyframe's whole
  /// (de-skewed) scan for the free-space test, seen from T_world_lidar, its pose before any loop
  /// correction (as earlier views are judged with the poses they were taken at); ignored
  /// without dynamic removal. Call take() first if a build is in flight.
  /// The beams are traced into free_space() stamped `stamp`; voxels last marked before
  /// forget_before are dropped first.
  void start(const KeyframeStore& keyframes, PointCloud scan_lidar, const Pose& T_world_lidar,
             int stamp = 0, int forget_before = 0);
  /// Waits for the build in flight; nullopt when there is none.
  std::optional<LocalMaps> take();
  /// The free space of the keyframes built so far (dynamic removal with free_space_voxels):
  /// read it only while no build is in flight (after take()).
  const FreeSpaceMap& free_space() const { return free_space_; }

 private:
  SensorModel sensor_;
  MappingConfig mapping_;
  DynamicRemovalConfig dynamic_removal_;
  SubMapWindow window_;      // touched by the build task only
  FreeSpaceMap free_space_;  // likewise
  /// Declared last: destroyed (waited for) before what the build reads.
  std::future<LocalMaps> next_;
};

}  // namespace legofn
