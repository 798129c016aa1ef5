#pragma once

#include <vector>

#include "legofn/core/types.hpp"
#include "legofn/mapping/keyframes.hpp"

namespace legofn {

/// Copies of consecutive keyframes, for work on another thread while the store goes on.
struct KeyframeWindow {
  int first = 0;  ///< store index of keyframes.front()
  std::vector<Keyframe> keyframes;

  int last() const { return first + static_cast<int>(keyframes.size()) - 1; }
  const Keyframe& at(int index) const { return keyframes.at(static_cast<size_t>(index - first)); }
};

/// The keyframes of a run (stage 6), and the one owner of their poses: the pose graph's
/// optimised poses come back through set_poses(), and nothing else writes them.
class KeyframeStore {
 public:
  const std::vector<Keyframe>& all() const { return keyframes_; }
  bool empty() const { return keyframes_.empty(); }
  int size() const { return static_cast<int>(keyframes_.size()); }
  const Keyframe& back() const { return keyframes_.back(); }
  const Keyframe& operator[](int i) const { return keyframes_.at(static_cast<size_t>(i)); }

  /// Appends a keyframe; returns its index (= its pose-graph node).
  int add(Keyframe keyframe);
  /// Node i's pose becomes keyframe i's (graph nodes and keyframes are added together).
  void set_poses(const std::vector<Pose>& T_world_keyframe);
  /// Copies of the latest `count` keyframes (fewer at the start of a run).
  KeyframeWindow latest(int count) const;

 private:
  std::vector<Keyframe> keyframes_;
};

}  // namespace legofn
