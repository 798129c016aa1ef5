#include <Eigen/Eigenvalues>
#include <cmath>
#include <unordered_map>

#include "legofn/registration/ndt_grid.hpp"

namespace legofn::registration {

namespace {

struct Moments {
  Vec3 sum = Vec3::Zero();
  Mat3 outer = Mat3::Zero();
  int count = 0;
};

Eigen::Vector3i voxel_of(const Vec3& p, double inv_resolution) {
  return (p * inv_resolution).array().floor().cast<int>();
}

}  // namespace

std::int64_t NdtGrid::key(const Eigen::Vector3i& v) const {
  // 21 bits per axis: +-1e6 cells, far beyond any LiDAR map at metre resolution.
  constexpr std::int64_t kOffset = 1 << 20, kMask = (1 << 21) - 1;
  return (((v.x() + kOffset) & kMask) << 42) | (((v.y() + kOffset) & kMask) << 21) |
         ((v.z() + kOffset) & kMask);
}

std::size_t NdtGrid::slot(std::int64_t key) const {
  // Fibonacci hashing of the packed key, then linear probing.
  std::size_t h =
      static_cast<std::size_t>(static_cast<std::uint64_t>(key) * 0x9E3779B97F4A7C15ull >> 20);
  while (true) {
    h &= mask_;
    if (cell_of_slot_[h] < 0 || keys_[h] == key) return h;
    ++h;
  }
}

NdtGrid::NdtGrid(const PointCloud& points, double resolution_m, int min_points)
    : resolution_m_(resolution_m) {
  const double inv = 1.0 / resolution_m;
  std::unordered_map<std::int64_t, std::size_t> moment_of_key;
  moment_of_key.reserve(points.size() / 4 + 16);
  std::vector<Moments> moments;
  std::vector<std::int64_t> keys, kept_keys;
  for (const Vec3& p : points) {
    const std::int64_t k = key(voxel_of(p, inv));
    auto [it, inserted] = moment_of_key.try_emplace(k, moments.size());
    if (inserted) {
      moments.emplace_back();
      keys.push_back(k);
    }
    Moments& m = moments[it->second];
    m.sum += p;
    m.outer.noalias() += p * p.transpose();
    ++m.count;
  }
  for (std::size_t c = 0; c < moments.size(); ++c) {
    const Moments& m = moments[c];
    if (m.count < min_points) continue;
    const double n = m.count;
    const Vec3 mean = m.sum / n;                                           // eq. 6
    const Mat3 cov = (m.outer - n * mean * mean.transpose()) / (n - 1.0);  // eq. 7
    Eigen::SelfAdjointEigenSolver<Mat3> eig;
    eig.computeDirect(cov);
    Vec3 values = eig.eigenvalues();
    if (!(values(2) > 1e-12)) continue;
    // A flat cell's covariance is (nearly) singular: lift small eigenvalues to 1% of the largest
    // (Magnusson 2009, section 6.2) so the inverse stays bounded.
    values = values.cwiseMax(0.01 * values(2));
    const Mat3& U = eig.eigenvectors();
    kept_keys.push_back(keys[c]);
    cells_.push_back({mean, U * values.cwiseInverse().asDiagonal() * U.transpose()});
  }
  std::size_t capacity = 16;
  while (capacity < 2 * cells_.size()) capacity *= 2;  // at most half full
  mask_ = capacity - 1;
  keys_.assign(capacity, 0);
  cell_of_slot_.assign(capacity, -1);
  for (std::size_t c = 0; c < cells_.size(); ++c) {
    const std::size_t h = slot(kept_keys[c]);
    keys_[h] = kept_keys[c];
    cell_of_slot_[h] = static_cast<std::int32_t>(c);
  }
}

int NdtGrid::lookup(const Vec3& p, bool neighbors, const Cell** out) const {
  constexpr int kOffsets[7][3] = {{0, 0, 0},  {1, 0, 0}, {-1, 0, 0}, {0, 1, 0},
                                  {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  const Eigen::Vector3i v = voxel_of(p, 1.0 / resolution_m_);
  int found = 0;
  for (int o = 0; o < (neighbors ? 7 : 1); ++o) {
    const std::int32_t c = cell_of_slot_[slot(
        key(v + Eigen::Vector3i(kOffsets[o][0], kOffsets[o][1], kOffsets[o][2])))];
    if (c >= 0) out[found++] = &cells_[static_cast<std::size_t>(c)];
  }
  return found;
}

}  // namespace legofn::registration
