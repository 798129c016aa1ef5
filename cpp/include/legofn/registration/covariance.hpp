#pragma once

#include <vector>

#include "legofn/kdtree.hpp"
#include "legofn/types.hpp"

namespace legofn::registration {

/// Local shape of a point's neighbourhood.
struct PointCovariance {
  /// GICP's plane model: eigenvalues replaced by (1e-3, 1, 1), so every neighbourhood is a
  /// thin disc along its two main directions (Segal et al. 2009).
  Mat3 covariance = Mat3::Identity();
  Vec3 normal = Vec3::Zero();  ///< eigenvector of the smallest eigenvalue; zero when unknown
  /// lambda2 / lambda0, smallest over largest eigenvalue of the raw covariance (paper eq. 1):
  /// 0 on a perfect plane, 1 for isotropic scatter.
  double roughness = 1.0;
};

/// Covariance of each point's k nearest neighbours (itself included), in parallel. Points with
/// fewer than 5 neighbours, or a degenerate neighbourhood, get the identity and roughness 1.
std::vector<PointCovariance> estimate_covariances(const PointCloud& cloud, const KdTree& tree,
                                                  int num_neighbors, int num_threads);

}  // namespace legofn::registration
