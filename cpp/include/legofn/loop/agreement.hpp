#pragma once

#include <string>
#include <vector>

#include "legofn/loop/closer.hpp"
#include "legofn/mapping/keyframes.hpp"

namespace legofn {

/// How a loop's correction of the query's estimate compares with what odometry can have drifted
/// since the match (LoopConfig::agreement_*, heading_*).
struct LoopAgreement {
  bool agrees = false;
  std::string reason;  ///< why it disagrees, or by how much it corrects
  /// Heading-weak keyframes whose unseen turn explains a heading correction beyond odometry's
  /// drift (oldest first); the pose graph should not hold their heading. Empty: none needed.
  std::vector<int> released;
};

/// The loop claims the query is at T_world_match * T_match_query. It agrees with odometry when
/// that moves the query by at most agreement_allowance_m + agreement_drift_ratio * d_observed +
/// agreement_weak_drift_ratio * d_weak and turns it by at most heading_allowance_rad +
/// heading_drift_rad_per_m * d (d: distance travelled since the match, d_weak the part of it
/// through heading-weak keyframes), or
/// when the correction is a rotation of what followed a heading-weak stretch about a point in
/// it (LoopConfig::heading_pivot_radius_m).
LoopAgreement agreement_with_odometry(const std::vector<Keyframe>& keyframes, int match, int query,
                                      const Pose& T_match_query, const LoopConfig& config);

/// Path length along the keyframe estimates between two keyframes.
double travelled_m(const std::vector<Keyframe>& keyframes, int from, int to);

}  // namespace legofn
