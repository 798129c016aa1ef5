#pragma once

#include <memory>

#include "legofn/features.hpp"
#include "legofn/types.hpp"

namespace legofn {

struct OdometryConfig {
  int max_iterations = 25;    ///< per LM step (LeGO-LOAM: 25)
  int reassociate_every = 5;  ///< iterations between correspondence searches (LeGO-LOAM: 5)
  /// Targets farther than this from a query point are no correspondence (LOAM scan-to-scan: 5 m).
  double max_correspondence_distance_m = 5.0;
  /// The second (and third) target point is searched this many rows around the first one.
  int max_row_gap = 2;
  /// A ground point's target plane must be inclined less than this (the targets also hold
  /// non-ground surfaces).
  double max_ground_tilt_rad = 0.35;
  double huber_threshold_m = 0.1;  ///< residuals above it are down-weighted (robust loss)
  /// Directions of the normal equations whose eigenvalue is below this are degenerate
  /// (Zhang et al. 2016, as in LOAM: 10); the update is projected off them.
  double degeneracy_eigenvalue_min = 10.0;
  double convergence_rotation_rad = 1e-5;
  double convergence_translation_m = 1e-5;
  /// Rounds of (step 1, step 2); another round runs while a round moved the estimate by more
  /// than round_translation_m or round_rotation_rad.
  int max_rounds = 3;
  double round_translation_m = 0.01;
  double round_rotation_rad = 0.0017;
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
