#include <Eigen/Eigenvalues>
#include <algorithm>
#include <numeric>

#include "legofn/registration/covariance.hpp"
#include "registration/optimizer.hpp"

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
  // One pass over the neighbours, in coordinates relative to the query point: offsets of a
  // metre or less keep E[dd^T] - E[d]E[d]^T free of cancellation even 100 m from the origin.
  const Vec3& q = cloud[i];
  Vec3 sum = Vec3::Zero();
  double xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
  for (std::size_t j = 0; j < found; ++j) {
    const Vec3 d = cloud[idx[j]] - q;
    sum += d;
    xx += d.x() * d.x();
    xy += d.x() * d.y();
    xz += d.x() * d.z();
    yy += d.y() * d.y();
    yz += d.y() * d.z();
    zz += d.z() * d.z();
  }
  const double inv_n = 1.0 / static_cast<double>(found);
  const Vec3 m = sum * inv_n;
  Mat3 cov;
  cov(0, 0) = xx * inv_n - m.x() * m.x();
  cov(0, 1) = cov(1, 0) = xy * inv_n - m.x() * m.y();
  cov(0, 2) = cov(2, 0) = xz * inv_n - m.x() * m.z();
  cov(1, 1) = yy * inv_n - m.y() * m.y();
  cov(1, 2) = cov(2, 1) = yz * inv_n - m.y() * m.z();
  cov(2, 2) = zz * inv_n - m.z() * m.z();
  Eigen::SelfAdjointEigenSolver<Mat3> eig;
  eig.computeDirect(cov);  // eigenvalues ascending: values(0) = lambda2, values(2) = lambda0
  const Vec3 values = eig.eigenvalues();
  if (!(values(2) > 1e-12)) return pc;
  const Mat3& U = eig.eigenvectors();
  // U diag(1e-3, 1, 1) U^T = I - (1 - 1e-3) n n^T for the orthonormal U: one outer product.
  const Vec3 n = U.col(0);
  pc.covariance = Mat3::Identity() - (1.0 - 1e-3) * (n * n.transpose());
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
  if (rank_.empty()) {
    rank_.resize(cloud_.size());
    const auto& order = tree_.leaf_order();
    for (std::size_t o = 0; o < order.size(); ++o) rank_[order[o]] = static_cast<std::uint32_t>(o);
  }
  // In the tree's leaf order (see require_all): matches arrive in source order, and a target
  // point's neighbours are then all over the tree.
  std::sort(missing.begin(), missing.end(),
            [&](std::size_t a, std::size_t b) { return rank_[a] < rank_[b]; });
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
