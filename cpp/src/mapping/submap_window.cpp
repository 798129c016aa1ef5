#include "legofn/mapping/submap_window.hpp"

#include <algorithm>

namespace legofn {
namespace {

PointCloud to_world(const PointCloud& cloud_lidar, const Pose& T_world_lidar) {
  PointCloud out;
  out.reserve(cloud_lidar.size());
  for (const Vec3& p : cloud_lidar) out.push_back(T_world_lidar * p);
  return out;
}

}  // namespace

void SubMapWindow::reset(const MappingConfig& config) {
  members_.clear();
  edge_.emplace(config.keyframes.edge_voxel_m);
  surf_.emplace(config.keyframes.surf_voxel_m);
}

std::unique_ptr<SubMap> SubMapWindow::update(const std::vector<Keyframe>& keyframes,
                                             const MappingConfig& config) {
  return update(KeyframeWindow{0, keyframes}, config);
}

std::unique_ptr<SubMap> SubMapWindow::update(const KeyframeWindow& window,
                                             const MappingConfig& config) {
  const KeyframeConfig& kc = config.keyframes;
  // Without a voxel grid the sub-map is every point: nothing to keep incrementally.
  if (kc.edge_voxel_m <= 0.0 || kc.surf_voxel_m <= 0.0)
    return SubMap::from_keyframes(window.keyframes, config);
  const int last = window.last();
  const int first = std::max(0, last - std::max(config.submap_keyframes, 1) + 1);

  bool stale = !edge_ || edge_->resolution_m() != kc.edge_voxel_m ||
               surf_->resolution_m() != kc.surf_voxel_m;
  for (const Member& m : members_) {
    // Exact comparison on purpose: any correction, however small, moves the clouds.
    stale = stale || m.index > last || m.index < window.first ||
            !(window.at(m.index).T_world_lidar.matrix() == m.T_world_lidar.matrix());
    if (stale) break;
  }
  if (stale) reset(config);

  while (!members_.empty() && members_.front().index < first) {
    edge_->remove(members_.front().edge_world);
    surf_->remove(members_.front().surf_world);
    members_.pop_front();
  }
  for (int i = members_.empty() ? first : members_.back().index + 1; i <= last; ++i) {
    const Keyframe& kf = window.at(i);
    Member m;
    m.index = i;
    m.T_world_lidar = kf.T_world_lidar;
    m.edge_world = to_world(kf.edge, kf.T_world_lidar);
    m.surf_world = to_world(kf.surf, kf.T_world_lidar);
    edge_->add(m.edge_world);
    surf_->add(m.surf_world);
    members_.push_back(std::move(m));
  }
  return std::make_unique<SubMap>(edge_->centroids(), surf_->centroids());
}

}  // namespace legofn
