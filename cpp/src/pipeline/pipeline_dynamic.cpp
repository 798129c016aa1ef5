// Stage 7 of Pipeline (the paper's step 2): the online removal of each keyframe and the final
// pass at the end of the run.
#include <algorithm>

#include "legofn/dynamic/final_pass.hpp"
#include "legofn/pipeline/pipeline.hpp"

namespace legofn {

ScanFeatures Pipeline::remove_dynamic_objects(const ScanFeatures& features, int scan_index,
                                              const Pose& T_world_lidar, FrameResult& result) {
  const DynamicRemovalConfig& dr = config_.dynamic_removal;
  ScanFeatures kept = features;
  if (dr.enabled && !keyframes_.empty()) {  // nothing seen before: no evidence
    // Support: the static map around us, i.e. the (already filtered) loop clouds of the latest
    // keyframes in the world frame. Free space: the earlier keyframes' range images and the
    // voxels their beams passed. All came with the sub-map (SubMapBuilder).
    const int keyframe = static_cast<int>(keyframes_.size());
    const std::vector<bool> dynamic = dynamic_filter_.find_dynamic(
        features.segmented, features.segmented_label, T_world_lidar, support_tree_.get(),
        previous_views_, dr.free_space_voxels ? &submap_builder_.free_space() : nullptr,
        free_space_min_keyframe(keyframe));
    RemovedPoints removed;
    removed.scan_index = scan_index;
    kept = remove_dynamic_points(features, dynamic, dr.feature_radius_m, removed.points_lidar);
    result.dynamic_points = static_cast<int>(removed.points_lidar.size());
    total_dynamic_points_ += removed.points_lidar.size();
    if (!removed.points_lidar.empty()) removed_.push_back(std::move(removed));
  }
  if (dr.enabled && dr.final_pass)
    clusters_.push_back(make_clusters(kept.segmented, kept.segmented_label, dr));
  return kept;
}

void Pipeline::keep_beams_between(int scan_index, const PointCloud& scan_lidar) {
  const DynamicRemovalConfig& dr = config_.dynamic_removal;
  if (!dr.enabled || !dr.final_pass || dr.final_scan_stride <= 0 || keyframes_.empty() ||
      scan_index % dr.final_scan_stride != 0)
    return;
  between_beams_.push_back(make_beams(RangeLookup(frontend_.sensor(), scan_lidar), scan_lidar, dr));
  between_scans_.push_back(scan_index);
}

int Pipeline::free_space_min_keyframe(int keyframe) const {
  return std::max(keyframe - config_.dynamic_removal.free_space_window_keyframes,
                  free_space_from_keyframe_);
}

void Pipeline::finish() {
  take_local_maps();  // the last keyframe's beams
  final_removed_.clear();
  const DynamicRemovalConfig& dr = config_.dynamic_removal;
  if (!dr.enabled || !dr.final_pass || keyframes_.empty()) return;
  std::vector<Pose> poses;
  for (const Keyframe& kf : keyframes_.all()) poses.push_back(kf.T_world_lidar);
  std::vector<Pose> between;
  for (const int scan : between_scans_) between.push_back(trajectory_pose(scan));
  final_removed_ = final_pass(beams_, clusters_, poses, dr, between_beams_, between);
}

std::vector<RemovedPoints> Pipeline::removed_dynamic_points() const {
  std::vector<RemovedPoints> out = removed_;
  for (std::size_t k = 0; k < final_removed_.size(); ++k)
    if (!final_removed_[k].empty())
      out.push_back(RemovedPoints{keyframes_[static_cast<int>(k)].scan_index, final_removed_[k]});
  return out;
}

std::size_t Pipeline::total_dynamic_points() const {
  std::size_t n = total_dynamic_points_;
  for (const PointCloud& c : final_removed_) n += c.size();
  return n;
}

PointCloud Pipeline::map() const {
  PointCloud map = merge_keyframes(keyframes_.all(), 0, keyframes_.size() - 1, KeyframeCloud::kAll,
                                   Pose::Identity(), config_.map_voxel_m);
  PointCloud removed_world;
  for (std::size_t k = 0;
       k < final_removed_.size() && k < static_cast<std::size_t>(keyframes_.size()); ++k)
    for (const Vec3& p : final_removed_[k])
      removed_world.push_back(keyframes_[static_cast<int>(k)].T_world_lidar * p);
  return without_near(map, removed_world, config_.dynamic_removal.final_radius_m);
}

}  // namespace legofn
