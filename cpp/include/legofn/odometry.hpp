#pragma once

#include <memory>

#include "legofn/features.hpp"
#include "legofn/types.hpp"

namespace legofn {

struct OdometryConfig {
  int max_iterations = 25;  ///< per LM step (LeGO-LOAM: 25)
  /// Targets farther than this from a query point are no correspondence (LOAM scan-to-scan: 5 m).
  double max_correspondence_distance_m = 5.0;
  /// The second (and third) target point is searched this many rows around the first one.
  int max_row_gap = 2;
  double huber_threshold_m = 0.1;  ///< residuals above it are down-weighted (robust loss)
  /// Directions of the normal equations whose eigenvalue is below this are degenerate
  /// (Zhang et al. 2016, as in LOAM: 10); the update is projected off them.
  double degeneracy_eigenvalue_min = 10.0;
  double convergence_rotation_rad = 1e-5;
  double convergence_translation_m = 1e-5;
  /// Start each scan from the previous motion (constant velocity) rather than identity.
  bool constant_velocity_prior = true;
};

struct OdometryResult {
  Pose T_prev_curr = Pose::Identity();
  bool degenerate = false;  ///< some direction was unobservable and kept its initial guess
  int iterations = 0;       ///< both LM steps together
  int num_planar_correspondences = 0;
  int num_edge_correspondences = 0;
};

/// LeGO-LOAM scan-to-scan odometry (stage 5): two-step Levenberg-Marquardt against the previous
/// scan's features. Step 1 matches ground planar points to planes and solves (tz, roll, pitch);
/// step 2 matches edge points to lines and solves (tx, ty, yaw) with step 1's result held. The
/// angles exist only as the local update of the LM; the state is a Pose.
class Odometry {
 public:
  explicit Odometry(const OdometryConfig& config = {});
  ~Odometry();
  Odometry(Odometry&&) noexcept;
  Odometry& operator=(Odometry&&) noexcept;

  /// Two-step LM against the previous scan's features; the first call returns identity.
  OdometryResult update(const ScanFeatures& features);
  const Pose& T_odom_lidar() const { return T_odom_lidar_; }  ///< accumulated

 private:
  struct Targets;  // the previous scan's features with per-row search structures
  OdometryConfig config_;
  Pose T_odom_lidar_ = Pose::Identity();
  Pose last_motion_ = Pose::Identity();
  std::unique_ptr<Targets> edges_, planes_;
};

}  // namespace legofn
