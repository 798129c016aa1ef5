#pragma once

#include <memory>
#include <optional>

#include "legofn/core/types.hpp"
#include "legofn/frontend/features.hpp"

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
  /// Residuals above it are down-weighted (Huber). Correct matches already sit 1-4 cm off at the
  /// true motion (silhouettes of trunks and crowns move with the viewpoint, biased along the
  /// motion: scan-to-scan steps come out ~1-3 % short on simulated orchards). 0.03 m cut that
  /// bias and the per-step error by 10-30 %, but on rough simulated ground it made tz noisier and
  /// the loop-closed demo cut less consistent (loop pairs 0.5 m off instead of 0.3 m): kept 0.1.
  double huber_threshold_m = 0.1;
  /// Degeneracy (Zhang et al. 2016, as in LOAM): directions of the normal equations whose
  /// eigenvalue is below this are not observable and the update is projected off them (they keep
  /// the prior). The equations are made unit-free first (rotations scaled by the matches' RMS
  /// lever arm), so an eigenvalue counts matches' worth of information: below 1 the direction is
  /// known no better than one residual's noise. LOAM's raw 10 mixed m and rad; on simulated
  /// orchard rows (12-38 flat ground matches, all inside the aisle) it froze roll on 60-80 % of
  /// the sweeps, and freezing at the constant-velocity prior cost accuracy on large steps.
  double degeneracy_eigenvalue_min = 1.0;
  /// The same test for step 2 (edges: tx, ty, yaw). It must be stricter: in an open field a
  /// handful of spurious "edges" (grass tufts and bumps the segmentation left off the ground,
  /// foliage seen at grazing angles) match lines that move with the sensor, and their 1-2
  /// matches' worth of information on the along-track axis passed the test of 1 and set tx to
  /// noise (simulated farm road: steps of -1 to +3 m for a true 0.15 m). Measured smallest
  /// eigenvalues: 16-18 at least in simulated orchard rows (scene1, scene3: 1500 sweeps each),
  /// 0.6-1.5 on the farm's open road; 5 sits between with a 3x margin on both sides.
  double edge_degeneracy_eigenvalue_min = 5.0;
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
  /// guess: where the LM starts and where unobservable directions stay (default: the previous
  /// result, constant velocity).
  OdometryResult update(const ScanFeatures& features,
                        const std::optional<Pose>& T_prev_curr_guess = std::nullopt);
  const Pose& T_odom_lidar() const { return T_odom_lidar_; }  ///< accumulated

 private:
  struct Targets;  // the previous scan's features with per-row search structures
  OdometryConfig config_;
  Pose T_odom_lidar_ = Pose::Identity();
  Pose last_motion_ = Pose::Identity();
  std::unique_ptr<Targets> edges_, planes_;
};

}  // namespace legofn
