#include <Eigen/Eigenvalues>
#include <algorithm>
#include <numeric>

#include "legofn/registration/covariance.hpp"
#include "legofn/registration/optimizer.hpp"

namespace legofn::registration {

PointCovariance estimate_covariance(const PointCloud& cloud, const KdTree& tree, std::size_t i,
                                    int num_neighbors) {
  constexpr std::size_t kMinNeighbors = 5;
  const std::size_t k = static_cast<std::size_t>(std::max(num_neighbors, 3));
  thread_local std::vector<std::size_t> idx;
  thread_local std::vector<double> sq;
  idx.resize(k);
  sq.resize(k);
  PointCovariance pc;
  const std::size_t found = tree.knn(cloud[i], k, idx.data(), sq.data());
  if (found < kMinNeighbors) return pc;
  Vec3 mean = Vec3::Zero();
  for (std::size_t j = 0; j < found; ++j) mean += cloud[idx[j]];
  mean /= static_cast<double>(found);
  Mat3 cov = Mat3::Zero();
  for (std::size_t j = 0; j < found; ++j) {
    const Vec3 d = cloud[idx[j]] - mean;
    cov.noalias() += d * d.transpose();
  }
  cov /= static_cast<double>(found);
  Eigen::SelfAdjointEigenSolver<Mat3> eig;
  eig.computeDirect(cov);  // eigenvalues ascending: values(0) = lambda2, values(2) = lambda0
  const Vec3 values = eig.eigenvalues();
  if (!(values(2) > 1e-12)) return pc;
  const Mat3& U = eig.eigenvectors();
  pc.covariance = U * Vec3(1e-3, 1.0, 1.0).asDiagonal() * U.transpose();
  pc.normal = U.col(0);
  pc.roughness = std::max(values(0), 0.0) / values(2);
  return pc;
}

std::vector<PointCovariance> estimate_covariances(const PointCloud& cloud, const KdTree& tree,
                                                  int num_neighbors, int num_threads) {
  std::vector<PointCovariance> out(cloud.size());
  const std::vector<std::size_t>& order = tree.leaf_order();  // cache-friendly, see require_all
  detail::parallel_for(order.size(), num_threads, [&](std::size_t o) {
    out[order[o]] = estimate_covariance(cloud, tree, order[o], num_neighbors);
  });
  return out;
}

LazyCovariances::LazyCovariances(const PointCloud& cloud, const KdTree& tree, int num_neighbors,
                                 const std::vector<PointCovariance>* eager)
    : cloud_(cloud), tree_(tree), num_neighbors_(num_neighbors), values_(eager) {
  if (eager == nullptr) {
    own_.resize(cloud.size());
    ready_.assign(cloud.size(), 0);
    values_ = &own_;
  }
}

void LazyCovariances::require(const std::vector<std::size_t>& indices, int num_threads) {
  if (ready_.empty()) return;
  std::vector<std::size_t> missing;
  for (std::size_t i : indices) {
    if (i >= ready_.size() || ready_[i]) continue;
    ready_[i] = 1;
    missing.push_back(i);
  }
  detail::parallel_for(missing.size(), num_threads, [&](std::size_t m) {
    own_[missing[m]] = estimate_covariance(cloud_, tree_, missing[m], num_neighbors_);
  });
  num_computed_ += missing.size();
}

void LazyCovariances::require_all(int num_threads) {
  // In the tree's leaf order: consecutive queries visit the same leaves, which stay in cache.
  require(tree_.leaf_order(), num_threads);
}

}  // namespace legofn::registration
