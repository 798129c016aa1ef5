#pragma once

#include <string>
#include <vector>

#include "legofn/core/types.hpp"

namespace legofn {

/// Robust loss on loop factors (odometry factors are never robustified):
/// kGnc: Geman-McClure by graduated non-convexity (Yang et al., RA-L 2020): starts convex, so
///       true loops pull a drifted chain in from far away, and ends redescending, so a loop
///       inconsistent with the rest loses its pull; kCauchy, kHuber (one solve) or kNone.
enum class RobustLoss { kGnc, kCauchy, kHuber, kNone };

/// Pose-graph back end (stage 10): one SE(3) node per keyframe, relative-pose factors for
/// odometry between consecutive keyframes and for accepted loops.
struct PoseGraphConfig {
  RobustLoss robust_loss = RobustLoss::kGnc;
  /// Kernel width in whitened units (sigmas of the 6-D residual); 4 ~ the 99 % chi^2 quantile
  /// for 6 degrees of freedom.
  double robust_scale = 4.0;
  double gnc_step = 1.4;  ///< the GNC control parameter is divided by this per round
  double odometry_sigma_translation_m = 0.02;  ///< per keyframe step
  double odometry_sigma_rotation_rad = 0.002;  ///< per keyframe step
  /// Heading sigma of an odometry step released by release_odometry_heading(): a turn the
  /// sensor did not see could have been anything, so ~1 rad leaves it to the loops.
  double released_heading_sigma_rad = 1.0;
  int max_iterations = 50;  ///< per solve
};

/// One relative-pose factor: T_from_to measured with a 6x6 information matrix in
/// (rx, ry, rz, tx, ty, tz) order, the order of registration::RegistrationResult::information.
struct PoseGraphEdge {
  int from = 0;
  int to = 0;
  Pose T_from_to = Pose::Identity();
  Mat6 information = Mat6::Identity();
  bool robust = false;  ///< loop factors are robust, odometry factors are not
};

class PoseGraph {
 public:
  explicit PoseGraph(const PoseGraphConfig& config = {});

  /// Appends a node with its initial estimate; the first node is held fixed (gauge freedom).
  /// Returns its index.
  int add_node(const Pose& T_world_node);
  /// Odometry factor between two nodes, with the configured odometry sigmas.
  void add_odometry_edge(int from, int to, const Pose& T_from_to);
  /// The odometry factor into `node` stops holding the rotation about its z axis (sigma
  /// released_heading_sigma_rad): a loop found the heading lost there, in a turn odometry had
  /// from the motion model only. The loop's heading correction then goes there, not into a bend
  /// of every step since the match. No-op without such a factor.
  void release_odometry_heading(int node);
  /// Loop factor between two nodes with the given information (robust).
  void add_loop_edge(int from, int to, const Pose& T_from_to, const Mat6& information);

  /// Solves with Ceres and updates every node's estimate. Returns false when Ceres reports
  /// failure (estimates then stay unchanged).
  bool optimize();

  int size() const { return static_cast<int>(poses_.size()); }
  const Pose& pose(int i) const { return poses_.at(static_cast<size_t>(i)); }
  const std::vector<Pose>& poses() const { return poses_; }
  const std::vector<PoseGraphEdge>& edges() const { return edges_; }

  /// Whitened squared residual of an edge at the current estimate (chi^2; ~6 for a consistent
  /// factor), so callers can tell which loops the robust loss rejected.
  double chi2(const PoseGraphEdge& edge) const;

 private:
  void check_node(int i) const;

  PoseGraphConfig config_;
  std::vector<Pose> poses_;
  std::vector<PoseGraphEdge> edges_;
};

}  // namespace legofn
