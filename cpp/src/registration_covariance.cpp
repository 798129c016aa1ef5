#include <Eigen/Eigenvalues>

#include "legofn/registration/covariance.hpp"
#include "legofn/registration/optimizer.hpp"

namespace legofn::registration {

std::vector<PointCovariance> estimate_covariances(const PointCloud& cloud, const KdTree& tree,
                                                  int num_neighbors, int num_threads) {
  const std::size_t k = static_cast<std::size_t>(std::max(num_neighbors, 3));
  std::vector<PointCovariance> out(cloud.size());
  constexpr std::size_t kMinNeighbors = 5;
  detail::parallel_for(cloud.size(), num_threads, [&](std::size_t i) {
    thread_local std::vector<std::size_t> idx;
    thread_local std::vector<double> sq;
    idx.resize(k);
    sq.resize(k);
    const std::size_t found = tree.knn(cloud[i], k, idx.data(), sq.data());
    if (found < kMinNeighbors) return;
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
    if (!(values(2) > 1e-12)) return;
    PointCovariance& pc = out[i];
    const Mat3& U = eig.eigenvectors();
    pc.covariance = U * Vec3(1e-3, 1.0, 1.0).asDiagonal() * U.transpose();
    pc.normal = U.col(0);
    pc.roughness = std::max(values(0), 0.0) / values(2);
  });
  return out;
}

}  // namespace legofn::registration
