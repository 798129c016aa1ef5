#include "legofn/mapping/keyframe_store.hpp"

#include <algorithm>

#include "legofn/core/error.hpp"

namespace legofn {

int KeyframeStore::add(Keyframe keyframe) {
  keyframes_.push_back(std::move(keyframe));
  return size() - 1;
}

void KeyframeStore::set_poses(const std::vector<Pose>& T_world_keyframe) {
  if (T_world_keyframe.size() != keyframes_.size())
    throw InvalidInput("keyframe store: one pose per keyframe expected");
  for (size_t i = 0; i < keyframes_.size(); ++i) keyframes_[i].T_world_lidar = T_world_keyframe[i];
}

KeyframeWindow KeyframeStore::latest(int count) const {
  KeyframeWindow window;
  window.first = std::max(0, size() - std::max(count, 0));
  window.keyframes.assign(keyframes_.begin() + window.first, keyframes_.end());
  return window;
}

}  // namespace legofn
