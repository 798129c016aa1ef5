#pragma once

#include <vector>

#include "legofn/core/sensor.hpp"
#include "legofn/core/types.hpp"
#include "legofn/dynamic/free_space_map.hpp"
#include "legofn/frontend/features.hpp"
#include "legofn/util/kdtree.hpp"

namespace legofn {

/// Paper step 2: moving objects (people, vehicles) are removed before a keyframe enters the map
/// and the loop registration. A cluster is dynamic when at least strong_free_ratio of its points
/// lie in free voxels (FreeSpaceMap), or when both hold:
///  - support: few of its points have a sub-map point within support_radius_m (KD-tree radius
///    search, as the paper describes), i.e. nothing static was seen there before;
///  - free space: many of its points lie where an earlier keyframe's beams passed through
///    (that scan measured a longer range along the same ray, or, within no_return_max_range_m,
///    no return at all in that pixel and its no_return_window_columns neighbours on each side),
///    i.e. the space was empty then.
/// Requiring both keeps newly seen static objects (no support, but never seen through). In an
/// orchard the tree rows occlude most of a neighbouring aisle from any one viewpoint, so the
/// free-space test looks through the range images of several earlier keyframes (a gap between
/// trees seen from one of them is enough); one view alone found a third as many moving points.
struct DynamicRemovalConfig {
  bool enabled = true;
  double support_radius_m = 0.3;
  double max_support_ratio = 0.3;     ///< dynamic only if at most this share has support
  double see_through_margin_m = 0.6;  ///< previous range must exceed ours by this much
  double min_free_ratio = 0.5;        ///< dynamic only if at least this share was seen through
  /// Free space: the full (de-skewed) scans of this many latest keyframes are looked through.
  /// 10 (about 10 m of driving): a person beyond a tree row is seen through a gap by one of
  /// them far more often (demo orchard, seed 2: recall 0.06 with 6, 0.41 with 10; seeds 0 and 1
  /// unchanged), while the static share removed stays at 1e-4 (porous crowns seen through by
  /// chance are kept by the support test and the no-return neighbourhood).
  int free_space_keyframes = 10;
  /// A beam with no return passed through: it is free space too. People in orchard aisles are
  /// mostly hit by beams at or above the horizon, which behind them reach the sky, so a
  /// longer-range return alone found a tenth of the moving points (simulated demo orchard).
  /// A porous crown also lets single beams through, so the pixel's neighbours in the same row
  /// must have no return or a longer one as well (speckle, not a gap); and only up to
  /// no_return_max_range_m, where a surface returns reliably (dark targets drop out far away).
  int no_return_window_columns = 1;
  double no_return_max_range_m = 40.0;
  int min_cluster_points = 10;  ///< smaller clusters are left to the segmentation
  /// Pipeline use: the support sub-map is the loop clouds of this many latest keyframes.
  int submap_keyframes = 10;
  /// Edge/planar feature points this close to a removed point are removed with it.
  double feature_radius_m = 0.3;
  /// Free space as voxels (FreeSpaceMap, DUFOMap's idea): every keyframe's whole scan is traced
  /// through voxels of free_space_voxel_m, each beam stopping free_space_hit_margin_m before its
  /// return; beams without a return (as above: no_return_window_columns) are traced for
  /// no_return_ray_m (0: not at all). The scan's beams are thinned to one per
  /// free_space_ray_voxel_m voxel of their returns. Online, a point counts as seen through also
  /// when its voxel was passed by a beam of the latest free_space_window_keyframes keyframes
  /// (none from before the last loop correction: the older poses moved).
  bool free_space_voxels = true;
  double free_space_voxel_m = 0.2;
  double free_space_hit_margin_m = 0.4;
  /// Beams do not mark voxels this close (in voxels) to a return of their own scan.
  int free_space_hit_inflation_voxels = 1;
  /// Beams are traced for at most this far: the orchard's free space that matters (aisles, the
  /// next rows) is near, and a beam's cost grows with its length.
  double free_space_max_range_m = 30.0;
  /// A point is in free space only if its voxel's six face neighbours are too (FreeSpaceMap).
  bool free_space_neighbours = true;
  double free_space_ray_voxel_m = 0.2;
  double no_return_ray_m = 20.0;
  int free_space_window_keyframes = 60;
  /// A cluster with this share of its points in free voxels is dynamic whatever its support: a
  /// trail of a mover not removed earlier supports the mover's next positions (and a standing
  /// picker supports itself). Voxels only: a range image sees through a trunk's top by a beam.
  /// Above 1: off. At 0.8 it removed no more on the simulated demo and scene1-short cuts (DA
  /// 0.887 without, 0.886 with on scene1-short) and moved their ATE by 1-2 mm.
  double strong_free_ratio = 1.1;
  /// At the end of the run (Pipeline::finish) the free space of all keyframes, at their final
  /// poses, judges every keyframe's clusters again (movers seen only by later keyframes: a
  /// vehicle parked, then gone); a cluster with at least final_min_free_ratio of its points in
  /// free voxels is dynamic, and map points within final_radius_m of its points leave map().
  bool final_pass = true;
  double final_min_free_ratio = 0.5;
  /// ... and each of those points' voxels was passed by at least this many scans per scan with
  /// a return in it (0: any pass). With the scans between keyframes a porous crown of the next
  /// row is seen through its gaps now and then and was taken for a mover (simulated demo
  /// orchard: 4-6 % of the static map points); its voxels are hit by most of the scans that
  /// look at them, while a mover's are hit only while it stood there.
  double final_min_passed_per_hit = 1.0;
  double final_radius_m = 0.25;
  /// Points kept per keyframe for the final pass (every k-th clustered point; 0: all).
  int final_max_points = 6000;
  /// The final pass also traces the beams of every final_scan_stride-th scan between keyframes
  /// (0: keyframes only), at its final pose (hung off its keyframe). A 16-beam sensor sees a
  /// mover beyond a tree row through gaps that open and close as it drives: a keyframe every
  /// metre or so sees few of them, and a vehicle on a track parallel to the path is crossed by
  /// each beam at one height only, so the space it left is seen empty from few viewpoints.
  /// Simulated demo orchard, the voxels of the movers' points a beam of another scan passed
  /// (14-30 m away): 53 % with the keyframes' beams, 83 % with every scan's. Off by default:
  /// with a keyframe every 0.5 m it took 3.5 -> 5.6 ms per scan more in the run's thread and
  /// ~0.08 MB per scan kept to the end of the run (800 MB over 10,000 scans), for DA 87.5 /
  /// 53.2 / 88.8 -> 87.5 / 58.2 / 92.2 % and SA 99.40 / 99.71 / 98.64 -> 99.22 / 99.42 / 98.04 %
  /// (demo, seeds 0-2, 150 scans).
  int final_scan_stride = 0;
};

/// Minimum range per pixel of a spherical range image, for the free-space test.
class RangeLookup {
 public:
  /// Returns outside [min_range_m, max_range_m] are ignored.
  RangeLookup(const SensorModel& sensor, const PointCloud& points_lidar);
  /// Measured range along the ray through p (LiDAR frame), or a negative value for no return.
  double range_along(const Vec3& p) const;
  /// Whether this scan's beams passed through p: the pixel's return is more than margin_m
  /// beyond p, or (p within max_no_return_m) the pixel and window_columns columns on each side
  /// have no return or one beyond p + margin_m. False outside the field of view.
  bool seen_through(const Vec3& p, double margin_m, int window_columns,
                    double max_no_return_m) const;
  /// Points range_m along the centre of every column_stride-th pixel with no return whose
  /// window_columns neighbours on each side have none either (the free space of the sky).
  PointCloud no_return_points(double range_m, int window_columns, int column_stride) const;

 private:
  bool pixel(const Vec3& p, int& row, int& col) const;
  std::vector<double> angles_rad_;
  int columns_ = 0;
  std::vector<float> range_;  ///< rows x columns, -1 = no return
};

/// An earlier keyframe's scan, for the free-space test.
struct PreviousView {
  RangeLookup ranges;  ///< of the full scan in its own (de-skewed) LiDAR frame
  Pose T_world_lidar;
};

class DynamicObjectFilter {
 public:
  DynamicObjectFilter(const SensorModel& sensor, const DynamicRemovalConfig& config);

  /// Per-point "dynamic" flags for a clustered keyframe cloud (labels: 0 ground, > 0 cluster id,
  /// ground is never dynamic). submap_world_tree indexes static map points in the world frame;
  /// a point counts as seen through when any of the `previous` views saw through it, or (with
  /// free_space) a beam stamped >= min_stamp passed through its voxel.
  std::vector<bool> find_dynamic(const PointCloud& points_lidar, const std::vector<int>& labels,
                                 const Pose& T_world_lidar, const KdTree* submap_world_tree,
                                 const std::vector<PreviousView>& previous,
                                 const FreeSpaceMap* free_space = nullptr, int min_stamp = 0) const;
  const SensorModel& sensor() const { return sensor_; }

 private:
  SensorModel sensor_;
  DynamicRemovalConfig config_;
};

/// The keyframe's features without the dynamic points: segmented points flagged in
/// `dynamic_segmented` (one flag per features.segmented point) and the edge / planar feature
/// points within feature_radius_m of one (the clouds a keyframe keeps; the odometry-only sharp
/// and flat sets are left as they are). The removed segmented points go to `removed`.
/// Final pass: per-point flags for one keyframe's clustered points (labels as find_dynamic),
/// a cluster of >= min_cluster_points being dynamic when at least min_free_ratio of its points
/// lie in voxels free_space saw through, each passed by at least min_passed_per_hit times as
/// many scans as had a return in it (FreeSpaceMap::mostly_seen_through; 0: any pass).
std::vector<bool> find_dynamic_in_free_space(const PointCloud& points_world,
                                             const std::vector<int>& labels,
                                             const FreeSpaceMap& free_space, int min_cluster_points,
                                             double min_free_ratio, bool neighbours = true,
                                             double min_passed_per_hit = 0.0);

ScanFeatures remove_dynamic_points(const ScanFeatures& features,
                                   const std::vector<bool>& dynamic_segmented,
                                   double feature_radius_m, PointCloud& removed);

}  // namespace legofn
