#pragma once

#include <memory>
#include <optional>
#include <vector>

#include "legofn/backend/pose_graph.hpp"
#include "legofn/core/sensor.hpp"
#include "legofn/core/types.hpp"
#include "legofn/dynamic/dynamic_removal.hpp"
#include "legofn/frontend/frontend.hpp"
#include "legofn/loop/closer.hpp"
#include "legofn/mapping/keyframe_store.hpp"
#include "legofn/mapping/keyframes.hpp"
#include "legofn/mapping/mapping.hpp"
#include "legofn/odometry/odometry.hpp"
#include "legofn/pipeline/submap_builder.hpp"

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
  double dynamic_ms = 0.0;  ///< dynamic-object removal of a keyframe (part of mapping_ms)
  double free_space_ms =
      0.0;  ///< tracing the last keyframe's beams, beside the scan (not in total)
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

/// LeGO-LOAM-FN, one scan at a time (stages 1-11, the paper's steps 1-2 hooked in).
/// World frame = the LiDAR frame of the first scan. process() is the list of steps; each step
/// is a component that owns its state.
class Pipeline {
 public:
  Pipeline(const SensorModel& sensor, const PipelineConfig& config);
  // A sub-map build in flight refers to this object's builder.
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  FrameResult process(const Scan& scan);

  /// T_world_lidar of every processed scan, recomputed from the latest optimised keyframes.
  std::vector<Pose> trajectory() const;
  /// Keyframe clouds in the world frame from the corrected poses, voxel-downsampled; after
  /// finish(), without what the final pass of dynamic-object removal found.
  PointCloud map() const;
  /// Ends the run: the final pass of dynamic-object removal (DynamicRemovalConfig::final_pass)
  /// over all keyframes at their final poses; its points join removed_dynamic_points(). Again
  /// after more scans: judged anew.
  void finish();
  const std::vector<LoopEvent>& loop_events() const { return loop_events_; }
  const std::vector<Keyframe>& keyframes() const { return keyframes_.all(); }
  const PipelineConfig& config() const { return config_; }
  /// Keyframes that lost points to dynamic-object removal, with those points: online (one entry
  /// per keyframe), then the final pass's (another entry per keyframe it took points from).
  std::vector<RemovedPoints> removed_dynamic_points() const;
  std::size_t total_dynamic_points() const;

 private:
  /// Steps 6 and 11 of a scan with too few features: the last motion, extrapolated.
  void extrapolate(int scan_index, FrameResult& result);
  /// Paper step 2: removes the keyframe's dynamic clusters (and the features on them) before
  /// they enter the map and loop registration.
  ScanFeatures remove_dynamic_objects(const ScanFeatures& features, int scan_index,
                                      const Pose& T_world_lidar, FrameResult& result);
  /// Adds the keyframe to the store and its node and odometry factor to the pose graph.
  int add_keyframe(const ScanFeatures& kept, int scan_index, double timestamp_s,
                   const Pose& T_world_lidar);
  /// Stages 8-9: loop candidates of the new keyframe, registered and gated; accepted loops
  /// become factors of the graph. Returns true when one was accepted.
  bool close_loops(int node, FrameResult& result);
  /// Stage 10: optimises the graph; the store takes the optimised poses. True on success.
  bool update_graph();
  /// Makes the latest keyframe's local maps (built beside this scan) current, if any; returns
  /// the time the build spent on free space.
  double take_local_maps();
  /// Keeps the beams of a scan between keyframes for the final pass (every final_scan_stride-th).
  void keep_beams_between(int scan_index, const PointCloud& scan_lidar);
  /// The oldest keyframe whose free space a query of keyframe `keyframe` may use.
  int free_space_min_keyframe(int keyframe) const;
  void record_pose(const Pose& T_world_lidar);
  /// T_world_lidar of an already processed scan from the current keyframe estimates.
  Pose trajectory_pose(int scan_index) const;

  PipelineConfig config_;
  FrontEnd frontend_;
  Odometry odometry_;
  std::optional<LoopCloser> loop_closer_;
  PoseGraph graph_;
  KeyframeStore keyframes_;
  DynamicObjectFilter dynamic_filter_;
  std::vector<LoopEvent> loop_events_;
  std::vector<RemovedPoints> removed_;
  std::size_t total_dynamic_points_ = 0;

  /// The local maps of the latest keyframe: the mapping sub-map, the support map of
  /// dynamic-object removal (loop clouds of its latest keyframes) and the range images of the
  /// latest keyframes' full scans, oldest first, for the free-space test (the keyframes' own
  /// clouds are downsampled and lack what the segmentation dropped).
  std::unique_ptr<SubMap> submap_;
  std::unique_ptr<KdTree> support_tree_;
  std::vector<PreviousView> previous_views_;
  /// Per keyframe, for the final pass: its beams and its clusters after the online removal.
  std::vector<KeyframeBeams> beams_;
  std::vector<KeyframeClusters> clusters_;
  /// The beams of scans between keyframes (DynamicRemovalConfig::final_scan_stride), and which
  /// scan each is, for the final pass to see them from the scans' final poses.
  std::vector<KeyframeBeams> between_beams_;
  std::vector<int> between_scans_;
  int free_space_from_keyframe_ = 0;       ///< free space older than this moved with a loop closure
  std::vector<PointCloud> final_removed_;  ///< per keyframe (LiDAR frame), by finish()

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
  /// Declared last: destroyed (its build waited for) before anything else.
  SubMapBuilder submap_builder_;
};

}  // namespace legofn
