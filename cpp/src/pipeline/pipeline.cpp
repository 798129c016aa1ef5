#include "legofn/pipeline/pipeline.hpp"

#include <chrono>
#include <cmath>

#include "legofn/core/error.hpp"
#include "legofn/frontend/deskew.hpp"
#include "legofn/registration/align.hpp"
#include "legofn/util/voxel_grid.hpp"
#include "util/scoped_timer.hpp"

namespace legofn {
namespace {

using Clock = std::chrono::steady_clock;
using detail::ScopedTimer;

std::optional<LoopCloser> make_loop_closer(const LoopConfig& config) {
  const std::optional<registration::Method> registration_method =
      legofn::registration_method(config.method);
  if (!registration_method) return std::nullopt;
  const registration::Method method = *registration_method;
  return LoopCloser(config, [method](const PointCloud& source, const PointCloud& target,
                                     const registration::RegistrationOptions& options) {
    return registration::align(source, target, method, options);
  });
}

/// The motion model of the mapping step: the last motion with its rotation scaled by
/// exp(-dt / decay_s) (MappingConfig::turn_rate_decay_s), its translation kept.
Pose predicted_motion(const Pose& last_motion, double dt_s, double decay_s) {
  if (decay_s <= 0.0) return last_motion;
  const Eigen::AngleAxisd w(last_motion.linear());
  Pose T = last_motion;
  T.linear() =
      Eigen::AngleAxisd(w.angle() * std::exp(-dt_s / decay_s), w.axis()).toRotationMatrix();
  return T;
}

/// What the constant-velocity prediction is worth over dt_s against one sweep: its error grows
/// (at least) linearly with the time it spans, so its information falls as (period / dt)^2.
/// Every 5th sweep of a weaving drive (scene3-short) predicts yaw 5-15 deg off; at full weight
/// that prior pulled mapping's weakest direction (often yaw, in unit-free terms) half-way to
/// it, and the run lost track (ATE 1.3 m against 0.06 m).
double prediction_weight(double period_s, double dt_s) {
  if (dt_s <= period_s) return 1.0;
  const double r = period_s / dt_s;
  return r * r;
}

}  // namespace

Pipeline::Pipeline(const SensorModel& sensor, const PipelineConfig& config)
    : config_(config),
      frontend_(sensor, config.frontend),
      odometry_(config.odometry),
      loop_closer_(make_loop_closer(config.loop)),
      graph_(config.pose_graph),
      dynamic_filter_(sensor, config.dynamic_removal),
      submap_builder_(frontend_.sensor(), config.mapping, config.dynamic_removal) {
  if (config_.mapping.submap_keyframes < 1)
    throw InvalidInput("pipeline: mapping.submap_keyframes must be >= 1");
  if (config_.loop.method != LoopMethod::kNone && config_.mapping.keyframes.loop_voxel_m <= 0.0)
    throw InvalidInput("pipeline: loop closure needs mapping.keyframes.loop_voxel_m > 0");
  const DynamicRemovalConfig& dr = config_.dynamic_removal;
  if (dr.enabled && (config_.mapping.keyframes.loop_voxel_m <= 0.0 || dr.submap_keyframes < 1 ||
                     dr.free_space_keyframes < 1))
    throw InvalidInput(
        "pipeline: dynamic removal needs mapping.keyframes.loop_voxel_m > 0, "
        "dynamic_removal.submap_keyframes >= 1 and dynamic_removal.free_space_keyframes >= 1");
}

FrameResult Pipeline::process(const Scan& scan) {
  const auto start = Clock::now();
  FrameResult result;
  StageTimes& times = result.times;
  result.num_points = static_cast<int>(scan.points.size());
  const int scan_index = static_cast<int>(anchors_.size());

  // 1-4. Range image, ground, clusters, features, as measured: scan-to-scan odometry matches
  // two sweeps distorted alike (constant velocity), so the raw pair measures the motion. De-skewing
  // each sweep with the previous estimate first feeds that estimate back into the next one; we
  // measured the loop gain above 1 (the estimate oscillated and diverged on simulated data).
  std::optional<SegmentedScan> segmented;
  ScanFeatures features;
  {
    ScopedTimer timer(times.features_ms);
    segmented.emplace(frontend_.segment(scan));
    features = frontend_.extract(scan, *segmented, Pose::Identity());
  }
  const auto num_features = features.edge_less_sharp.size() + features.planar_less_flat.size();
  if (num_features < static_cast<size_t>(config_.min_feature_points)) {
    extrapolate(scan_index, result);
    times.total_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    return result;
  }

  // 5. Odometry: motion since the previous scan, integrated onto that scan's world pose. It
  // starts from the refined motion of the previous scan (constant velocity), where its own
  // unobservable directions stay: started from its own previous estimate, one sweep fitted to a
  // few spurious edges on an open field set a wrong velocity that every later degenerate sweep
  // kept (simulated farm road: steps of 1.4 m for a true 0.15 m).
  OdometryResult odom;
  {
    ScopedTimer timer(times.odometry_ms);
    std::optional<Pose> guess;
    if (config_.odometry.constant_velocity_prior) guess = last_motion_;
    odom = odometry_.update(features, guess);
  }
  result.degenerate = odom.degenerate;
  Pose T_world_lidar = T_world_last_odom_ * odom.T_prev_curr;

  // De-skew for the map: the sweep's own motion (constant velocity over one sweep) moves every
  // point to the sweep-start pose before scan-to-map matching and before it enters the map.
  // The odometry spans the time since the previous matched scan, which is several sweeps when
  // scans were skipped (a --stride cut, dropped frames): one sweep's share of it is the motion
  // during this sweep (used as is, it over-corrects by the skipped sweeps: loop registrations
  // of 5th-sweep cuts were off by up to 0.16 rad in yaw).
  const double period_s = frontend_.sensor().scan_period_s;
  const double since_prev_s =
      last_odom_timestamp_s_ ? scan.timestamp - *last_odom_timestamp_s_ : period_s;
  last_odom_timestamp_s_ = scan.timestamp;
  const Pose T_sweep_motion = since_prev_s > 1.5 * period_s
                                  ? interpolate_motion(odom.T_prev_curr, period_s / since_prev_s)
                                  : odom.T_prev_curr;
  // The whole sweep de-skewed once: for the features and, at a keyframe, the free-space test of
  // later keyframes. Empty: no per-point time, the raw points serve.
  PointCloud deskewed;
  if (config_.frontend.deskew && !scan.time.empty()) {
    ScopedTimer timer(times.features_ms);
    deskewed = deskew(scan.points, scan.time, T_sweep_motion, period_s);
    features = frontend_.place(*segmented, deskewed);
  }

  // 6. Mapping: refine against the sub-map of the latest keyframes.
  bool keyframe = false;
  {
    ScopedTimer timer(times.mapping_ms);
    times.free_space_ms = take_local_maps();
    if (submap_) {
      const MappingConfig& mc = config_.mapping;
      const MappingResult m = match_scan_to_map(
          voxel_downsample_capped(features.edge_less_sharp, mc.keyframes.edge_voxel_m,
                                  mc.keyframes.scan_max_edge_points),
          voxel_downsample_capped(features.planar_less_flat, mc.keyframes.surf_voxel_m,
                                  mc.keyframes.scan_max_surf_points),
          *submap_, T_world_lidar, mc,
          T_world_last_odom_ * predicted_motion(last_motion_, since_prev_s, mc.turn_rate_decay_s),
          prediction_weight(period_s, since_prev_s));
      T_world_lidar = m.T_world_lidar;
      result.degenerate = result.degenerate || m.degenerate;
      result.heading_weak = !m.matched || m.heading_information < mc.prior_eigenvalue;
      heading_weak_since_keyframe_ = heading_weak_since_keyframe_ || result.heading_weak;
    }
    keyframe = keyframes_.empty() ||
               is_new_keyframe(keyframes_.back().T_world_lidar.inverse() * T_world_lidar,
                               config_.mapping.keyframes);
  }

  // 7-10. A keyframe: dynamic-object removal, the map, loop closure, the pose graph, and the
  // local maps of the next scans.
  if (keyframe) {
    result.is_keyframe = true;
    int node = 0;
    {
      ScopedTimer timer(times.mapping_ms);
      ScanFeatures kept;
      {
        ScopedTimer dynamic_timer(times.dynamic_ms);
        kept = remove_dynamic_objects(features, scan_index, T_world_lidar, result);
      }
      node = add_keyframe(kept, scan_index, scan.timestamp, T_world_lidar);
    }
    if (loop_closer_) {
      bool accepted = false;
      {
        ScopedTimer timer(times.loop_ms);
        accepted = close_loops(node, result);
      }
      if (accepted) {
        ScopedTimer timer(times.pose_graph_ms);
        result.loop_closed = update_graph();
        // Free space traced at the poses before the correction no longer fits the map.
        if (result.loop_closed) free_space_from_keyframe_ = static_cast<int>(keyframes_.size());
      }
    }
    ScopedTimer timer(times.mapping_ms);
    // The whole sweep, de-skewed like the features, for the free-space test of later keyframes,
    // seen from the keyframe's pose before any loop correction.
    PointCloud scan_lidar;
    if (config_.dynamic_removal.enabled)
      scan_lidar = deskewed.empty() ? PointCloud(scan.points) : std::move(deskewed);
    const int stamp = static_cast<int>(keyframes_.size()) - 1;
    submap_builder_.start(keyframes_, std::move(scan_lidar), T_world_lidar, stamp,
                          free_space_min_keyframe(stamp + 1));
    T_world_lidar = keyframes_.back().T_world_lidar;  // corrected if a loop was closed
  }

  // 11. Transform integration: hang the scan off the latest (optimised) keyframe. The refined
  // motion extrapolates a scan with too few features.
  if (!result.loop_closed) last_motion_ = T_world_last_odom_.inverse() * T_world_lidar;
  T_world_last_odom_ = T_world_lidar;
  record_pose(T_world_lidar);
  result.T_world_lidar = T_world_lidar;
  if (!keyframe) {
    ScopedTimer timer(times.dynamic_ms);
    keep_beams_between(scan_index, deskewed.empty() ? scan.points : deskewed);
  }
  times.total_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  return result;
}

void Pipeline::extrapolate(int scan_index, FrameResult& result) {
  // Nothing to match: extrapolate the last motion. Odometry keeps its previous scan, so the
  // next update spans the gap and T_world_last_odom_ stays where it was.
  result.too_few_points = true;
  result.heading_weak = heading_weak_since_keyframe_ = true;
  result.T_world_lidar = trajectory_pose(scan_index - 1) * last_motion_;
  record_pose(result.T_world_lidar);
}

int Pipeline::add_keyframe(const ScanFeatures& kept, int scan_index, double timestamp_s,
                           const Pose& T_world_lidar) {
  Keyframe kf =
      make_keyframe(kept, scan_index, timestamp_s, T_world_lidar, config_.mapping.keyframes);
  kf.heading_weak = heading_weak_since_keyframe_;
  heading_weak_since_keyframe_ = false;
  keyframes_.add(std::move(kf));
  const int node = graph_.add_node(T_world_lidar);
  if (node > 0)
    graph_.add_odometry_edge(node - 1, node, graph_.pose(node - 1).inverse() * T_world_lidar);
  return node;
}

bool Pipeline::close_loops(int node, FrameResult& result) {
  bool accepted = false;
  for (const LoopAttempt& attempt : loop_closer_->try_close(keyframes_.all(), node)) {
    loop_events_.push_back(attempt.event);
    ++result.loop_candidates;
    result.times.loop_registration_ms += attempt.event.time_ms;
    if (!attempt.constraint) continue;
    const LoopConstraint& c = *attempt.constraint;
    graph_.add_loop_edge(c.match_keyframe, c.query_keyframe, c.T_match_query, c.information);
    for (const int k : c.heading_released) graph_.release_odometry_heading(k);
    accepted = true;
  }
  return accepted;
}

bool Pipeline::update_graph() {
  if (!graph_.optimize()) return false;
  keyframes_.set_poses(graph_.poses());
  return true;
}

double Pipeline::take_local_maps() {
  std::optional<LocalMaps> next = submap_builder_.take();
  if (!next) return 0.0;
  if (next->beams) beams_.push_back(std::move(*next->beams));
  submap_ = std::move(next->submap);
  support_tree_ = std::move(next->support);
  if (next->view) {
    previous_views_.push_back(std::move(*next->view));
    const int keep = config_.dynamic_removal.free_space_keyframes;
    if (static_cast<int>(previous_views_.size()) > keep)
      previous_views_.erase(previous_views_.begin(), previous_views_.end() - keep);
  }
  return next->free_space_ms;
}

Pose Pipeline::trajectory_pose(int scan_index) const {
  if (scan_index < 0) return Pose::Identity();
  const Anchor& a = anchors_[static_cast<size_t>(scan_index)];
  if (a.keyframe < 0) return a.T_keyframe_lidar;
  return keyframes_[a.keyframe].T_world_lidar * a.T_keyframe_lidar;
}

void Pipeline::record_pose(const Pose& T_world_lidar) {
  Anchor a;
  a.keyframe = static_cast<int>(keyframes_.size()) - 1;
  a.T_keyframe_lidar =
      a.keyframe < 0 ? T_world_lidar : keyframes_.back().T_world_lidar.inverse() * T_world_lidar;
  anchors_.push_back(a);
}

std::vector<Pose> Pipeline::trajectory() const {
  std::vector<Pose> poses;
  poses.reserve(anchors_.size());
  for (size_t i = 0; i < anchors_.size(); ++i)
    poses.push_back(trajectory_pose(static_cast<int>(i)));
  return poses;
}

}  // namespace legofn
