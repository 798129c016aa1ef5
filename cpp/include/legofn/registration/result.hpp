#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "legofn/types.hpp"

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
};

}  // namespace legofn::registration
