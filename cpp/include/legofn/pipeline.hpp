#pragma once

#include <future>
#include <memory>
#include <optional>
#include <vector>

#include "legofn/dynamic_removal.hpp"
#include "legofn/frontend.hpp"
#include "legofn/keyframes.hpp"
#include "legofn/loop_closure.hpp"
#include "legofn/mapping.hpp"
#include "legofn/odometry.hpp"
#include "legofn/pose_graph.hpp"
#include "legofn/sensor.hpp"
#include "legofn/submap_window.hpp"
#include "legofn/types.hpp"

namespace legofn {

/// Every parameter of the system; the defaults here are the only defaults (Python reads them
/// through the bindings, config/default.yaml documents them).
struct PipelineConfig {
  FrontEndConfig frontend;
  OdometryConfig odometry;
  MappingConfig mapping;
  LoopConfig loop;
  PoseGraphConfig pose_graph;
  DynamicRemovalConfig dynamic_removal;
  double map_voxel_m = 0.2;     ///< downsampling of map()
  int min_feature_points = 50;  ///< fewer edge + planar points: the scan is extrapolated
};

/// Wall time of each stage for one scan, ms.
struct StageTimes {
  double features_ms = 0.0;  ///< projection, ground segmentation, clustering, features
  double odometry_ms = 0.0;
  double mapping_ms = 0.0;  ///< scan-to-sub-map matching and keyframe bookkeeping
  double loop_ms = 0.0;     ///< candidate search and registration
  double loop_registration_ms =
      0.0;  ///< of that, target sub-maps and registrations (all candidates)
  double pose_graph_ms = 0.0;
  double total_ms = 0.0;
};

struct FrameResult {
  Pose T_world_lidar = Pose::Identity();  ///< current best estimate
  bool is_keyframe = false;
  bool degenerate = false;      ///< odometry or mapping froze a direction
  bool heading_weak = false;    ///< the heading came from the motion model (Keyframe)
  bool too_few_points = false;  ///< extrapolated from the previous motion, not matched
  bool loop_closed = false;     ///< a loop was accepted and the graph re-optimised
  int num_points = 0;           ///< input points
  int dynamic_points = 0;       ///< segmented points removed as dynamic (keyframes only)
  int loop_candidates = 0;      ///< loop candidates registered for this scan
  StageTimes times;
};

/// The points dynamic-object removal took out of one keyframe, in that scan's (de-skewed) LiDAR
/// frame, so they can be scored against ground-truth labels.
struct RemovedPoints {
  int scan_index = 0;
  PointCloud points_lidar;
};

/// LeGO-LOAM, one scan at a time (design stages 1-11, dynamic-object removal hooked in).
/// World frame = the LiDAR frame of the first scan.
class Pipeline {
 public:
  Pipeline(const SensorModel& sensor, const PipelineConfig& config);
  // A sub-map build in flight refers to this object.
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  FrameResult process(const Scan& scan);

  /// T_world_lidar of every processed scan, recomputed from the latest optimised keyframes.
  std::vector<Pose> trajectory() const;
  /// Keyframe clouds in the world frame from the corrected poses, voxel-downsampled.
  PointCloud map() const;
  const std::vector<LoopEvent>& loop_events() const { return loop_events_; }
  const std::vector<Keyframe>& keyframes() const { return keyframes_; }
  const PipelineConfig& config() const { return config_; }
  /// Keyframes that lost points to dynamic-object removal, with those points.
  const std::vector<RemovedPoints>& removed_dynamic_points() const { return removed_; }
  std::size_t total_dynamic_points() const { return total_dynamic_points_; }

 private:
  /// Paper step 2: removes the keyframe's dynamic clusters (and the features on them) before
  /// they enter the map and loop registration. Call before the keyframe is added.
  ScanFeatures filter_dynamic_objects(const ScanFeatures& features, int scan_index,
                                      const Pose& T_world_lidar, FrameResult& result);
  /// Adds the keyframe and its odometry factor; tries a loop and re-optimises on success.
  /// scan_lidar is the whole (de-skewed) scan, kept for the free-space test of later keyframes.
  /// Returns true when the graph was re-optimised.
  bool add_keyframe(const ScanFeatures& features, PointCloud scan_lidar, int scan_index,
                    double timestamp_s, const Pose& T_world_lidar, FrameResult& result);
  /// Waits for the sub-map being built for the latest keyframe (if any) and makes it current,
  /// with the dynamic-removal support map and that keyframe's range image (free-space views).
  /// keyframes_ must not be written before this (the build reads it).
  void take_submap();
  void record_pose(const Pose& T_world_lidar);
  /// T_world_lidar of an already processed scan from the current keyframe estimates.
  Pose trajectory_pose(int scan_index) const;

  PipelineConfig config_;
  FrontEnd frontend_;
  Odometry odometry_;
  std::optional<LoopCloser> loop_closer_;
  PoseGraph graph_;
  std::vector<Keyframe> keyframes_;
  std::unique_ptr<SubMap> submap_;
  /// Loop clouds of the latest dynamic_removal.submap_keyframes keyframes (world frame), the
  /// support map of dynamic-object removal; built with the sub-map.
  std::unique_ptr<KdTree> support_tree_;
  SubMapWindow submap_window_;  // used by the build task only
  std::vector<LoopEvent> loop_events_;
  DynamicObjectFilter dynamic_filter_;
  /// Range images of the latest keyframes' full scans, oldest first, for the free-space test
  /// (the keyframes' own clouds are downsampled and lack what the segmentation dropped).
  std::vector<PreviousView> previous_views_;
  std::vector<RemovedPoints> removed_;
  std::size_t total_dynamic_points_ = 0;

  /// Per scan: the keyframe it hangs off (-1: before the first) and the pose relative to it, so
  /// a correction of the keyframes moves every scan (transform integration, stage 11).
  struct Anchor {
    int keyframe = -1;
    Pose T_keyframe_lidar = Pose::Identity();
  };
  std::vector<Anchor> anchors_;
  Pose T_world_last_odom_ = Pose::Identity();    ///< last scan that went through odometry
  Pose last_motion_ = Pose::Identity();          ///< refined T_prev_curr of the last matched scan
  std::optional<double> last_odom_timestamp_s_;  ///< of the last scan that went through odometry
  bool heading_weak_since_keyframe_ = false;     ///< Keyframe::heading_weak of the next keyframe
  /// The sub-map with the latest keyframe, built while the next scan goes through the front end
  /// and odometry. Declared last: destroyed (waited for) before what the build reads.
  struct NextMaps {
    std::unique_ptr<SubMap> submap;
    std::unique_ptr<KdTree> support;   ///< null without dynamic removal
    std::optional<PreviousView> view;  ///< the latest keyframe's, with dynamic removal
  };
  std::future<NextMaps> next_submap_;
};

}  // namespace legofn
