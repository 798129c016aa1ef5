#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "legofn/core/types.hpp"

namespace legofn::registration {

/// What every registration method returns (icp, plane_icp, gicp, faster_gicp, ndt, fn).
struct RegistrationResult {
  Pose T_target_source = Pose::Identity();  ///< maps source points into the target frame
  bool converged = false;
  int iterations = 0;
  std::size_t num_inliers = 0;      ///< correspondences inside max_correspondence_distance_m
  double fitness = 0.0;             ///< mean squared inlier distance, m^2
  Mat6 information = Mat6::Zero();  ///< from the final Hessian, (rx, ry, rz, tx, ty, tz) order
};

/// Faster_GICP's two acceptance-rejection filters (paper section 2.3 step 3, eq. 1-5).
struct FasterGicpOptions {
  /// Std-dev of the Gaussian target on the roughness lambda2/lambda0 (eq. 2): a source point is
  /// kept with probability exp(-roughness^2 / (2 sigma^2)) (eq. 4).
  double sigma = 0.25;
  /// Std-dev of the Gaussian target on the association residual d_i (eq. 5): an association is
  /// rejected with probability exp(-d_i^2 / (2 sigma_d^2)), small residuals contribute little.
  double sigma_d = 0.5;
  double min_kept_fraction = 0.35;  ///< floor of either filter: never keep fewer than this
};

/// NDT on a voxel grid of the target (paper section 2.3 step 4, eq. 6-9, Magnusson's score).
struct NdtOptions {
  double resolution_m = 1.0;       ///< cell size
  int min_points_per_cell = 5;     ///< cells with fewer points carry no distribution
  double outlier_ratio = 0.55;     ///< mixes a uniform outlier term into the score (d1, d2)
  double max_step_m = 0.5;         ///< Newton steps longer than this are shortened first
  int max_line_search_steps = 10;  ///< halvings of the step before giving up
  bool neighbor_cells = false;     ///< also score against the 6 face neighbours (7x the work)
};

/// fn's last stage, an engineering choice beyond the paper (docs/benchmarks.md has the
/// measurements): on sparse 16-beam orchard scans NDT's optimum (eq. 8-9 on 1 m cells) was
/// further from the truth than GICP's on most revisit pairs, so fn's NDT result is the start of
/// a GICP polish on every source point instead of the answer.
struct FnOptions {
  /// false: the paper's fn exactly (faster_gicp, then NDT's result is returned).
  bool gicp_polish = true;
};

/// Options shared by every method; method-specific knobs have their own structs.
struct RegistrationOptions {
  Pose T_target_source_guess = Pose::Identity();
  double downsampling_resolution_m = 0.25;  ///< voxel size; <= 0 disables downsampling
  double max_correspondence_distance_m = 1.0;
  int max_iterations = 64;
  int num_neighbors = 20;           ///< for per-point covariances
  double translation_eps_m = 1e-4;  ///< convergence on the step
  double rotation_eps_rad = 1e-4;
  int num_threads = 1;
  std::uint64_t seed = 42;  ///< random sampling in faster_gicp is seeded: same input, same output
  FasterGicpOptions faster_gicp;
  NdtOptions ndt;
  FnOptions fn;
};

}  // namespace legofn::registration
