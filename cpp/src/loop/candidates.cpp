#include "legofn/loop/candidates.hpp"

#include <cmath>

#include "legofn/core/error.hpp"

namespace legofn {

std::optional<int> find_loop_candidate(const std::vector<Keyframe>& keyframes, int query,
                                       double search_radius_m, double time_gap_s) {
  if (query < 0 || query >= static_cast<int>(keyframes.size()))
    throw InvalidInput("loop detection: query keyframe out of range");
  const Keyframe& q = keyframes[static_cast<size_t>(query)];
  const Vec3 position = q.T_world_lidar.translation();
  std::optional<int> best;
  double best_sq_m2 = search_radius_m * search_radius_m;
  for (size_t i = 0; i < keyframes.size(); ++i) {
    const Keyframe& kf = keyframes[i];
    if (static_cast<int>(i) == query || std::abs(q.timestamp_s - kf.timestamp_s) <= time_gap_s)
      continue;
    const double sq_m2 = (kf.T_world_lidar.translation() - position).squaredNorm();
    if (sq_m2 <= best_sq_m2) {
      best_sq_m2 = sq_m2;
      best = static_cast<int>(i);
    }
  }
  return best;
}

}  // namespace legofn
