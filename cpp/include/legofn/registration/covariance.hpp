#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "legofn/core/types.hpp"
#include "legofn/util/kdtree.hpp"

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

/// Covariance of point i's k nearest neighbours (itself included). Fewer than 5 neighbours, or
/// a degenerate neighbourhood, give the identity and roughness 1.
PointCovariance estimate_covariance(const PointCloud& cloud, const KdTree& tree, std::size_t i,
                                    int num_neighbors);

/// estimate_covariance for every point, in parallel.
std::vector<PointCovariance> estimate_covariances(const PointCloud& cloud, const KdTree& tree,
                                                  int num_neighbors, int num_threads);

/// Covariances computed on first use. GICP needs them only for the points it matches (a third
/// to a half of a loop target's points are never matched), and the kNN behind each one is the
/// most expensive step of the registration. Entries equal estimate_covariances' exactly.
class LazyCovariances {
 public:
  /// With eager (the covariances of a PreparedCloud), require() does nothing.
  LazyCovariances(const PointCloud& cloud, const KdTree& tree, int num_neighbors,
                  const std::vector<PointCovariance>* eager = nullptr);

  /// Computes the entries of indices not computed yet, in parallel. Indices >= size() are
  /// skipped (the "no match" marker).
  void require(const std::vector<std::size_t>& indices, int num_threads);

  /// Every entry (the filters of faster_gicp read every roughness).
  void require_all(int num_threads);

  /// Valid after require() covered i.
  const PointCovariance& operator[](std::size_t i) const { return (*values_)[i]; }

  std::size_t num_computed() const { return num_computed_; }

 private:
  const PointCloud& cloud_;
  const KdTree& tree_;
  int num_neighbors_;
  std::vector<PointCovariance> own_;
  std::vector<char> ready_;
  std::vector<std::uint32_t> rank_;  // place of each point in the tree's leaf order
  const std::vector<PointCovariance>* values_;
  std::size_t num_computed_ = 0;
};

}  // namespace legofn::registration
