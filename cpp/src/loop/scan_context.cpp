#include "legofn/loop/scan_context.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "legofn/core/error.hpp"

namespace legofn {

Eigen::MatrixXd make_scan_context(const PointCloud& points_lidar, const ScanContextConfig& config) {
  if (config.rings <= 0 || config.sectors <= 0 || config.max_radius_m <= 0.0) {
    throw InvalidInput("scan context: rings, sectors and max_radius_m must be positive");
  }
  Eigen::MatrixXd desc = Eigen::MatrixXd::Zero(config.rings, config.sectors);
  const double ring_step = config.max_radius_m / config.rings;
  const double sector_step = 2.0 * M_PI / config.sectors;
  for (const Vec3& p : points_lidar) {
    if (!p.allFinite()) continue;
    const double r = std::hypot(p.x(), p.y());
    if (r >= config.max_radius_m || r < 1e-3) continue;
    const double azimuth = std::atan2(p.y(), p.x()) + M_PI;  // [0, 2 pi]
    const int ring = std::min(static_cast<int>(r / ring_step), config.rings - 1);
    const int sector = std::min(static_cast<int>(azimuth / sector_step), config.sectors - 1);
    // Heights are shifted so that the ground is near 0 and empty bins (0) stay the minimum.
    const double h = std::max(0.0, p.z() + config.lidar_height_m);
    desc(ring, sector) = std::max(desc(ring, sector), h);
  }
  return desc;
}

Eigen::VectorXd ring_key(const Eigen::MatrixXd& descriptor) { return descriptor.rowwise().mean(); }

double scan_context_distance(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, int* best_shift) {
  const int sectors = static_cast<int>(a.cols());
  double best = 1.0;
  int best_s = 0;
  for (int s = 0; s < sectors; ++s) {
    // Mean cosine distance over the columns that are non-empty in both (the SC paper's eq. 5).
    double sum = 0.0;
    int used = 0;
    for (int c = 0; c < sectors; ++c) {
      const auto ca = a.col((c + s) % sectors);
      const auto cb = b.col(c);
      const double na = ca.norm();
      const double nb = cb.norm();
      if (na < 1e-9 || nb < 1e-9) continue;
      sum += 1.0 - ca.dot(cb) / (na * nb);
      ++used;
    }
    const double d = used > 0 ? sum / used : 1.0;
    if (d < best) {
      best = d;
      best_s = s;
    }
  }
  if (best_shift) *best_shift = best_s;
  return best;
}

int ScanContextDatabase::add(const PointCloud& points_lidar) {
  descriptors_.push_back(make_scan_context(points_lidar, config_));
  keys_.push_back(ring_key(descriptors_.back()));
  return static_cast<int>(descriptors_.size()) - 1;
}

ScanContextMatch ScanContextDatabase::query(const PointCloud& points_lidar, int max_index) const {
  return query_descriptor(make_scan_context(points_lidar, config_), max_index);
}

ScanContextMatch ScanContextDatabase::query_descriptor(const Eigen::MatrixXd& desc,
                                                       int max_index) const {
  ScanContextMatch match;
  const int n = std::min<int>(max_index, static_cast<int>(descriptors_.size()));
  if (n <= 0) return match;
  // Stage 1: nearest ring keys (rotation invariant, cheap); stage 2: full descriptor distance.
  const Eigen::VectorXd key = ring_key(desc);
  std::vector<int> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  const int k = std::min(n, std::max(1, config_.ring_key_candidates));
  std::partial_sort(order.begin(), order.begin() + k, order.end(), [&](int i, int j) {
    return (keys_[static_cast<std::size_t>(i)] - key).squaredNorm() <
           (keys_[static_cast<std::size_t>(j)] - key).squaredNorm();
  });
  for (int c = 0; c < k; ++c) {
    const int idx = order[static_cast<std::size_t>(c)];
    int shift = 0;
    const double d =
        scan_context_distance(desc, descriptors_[static_cast<std::size_t>(idx)], &shift);
    if (d < match.distance) {
      match.distance = d;
      match.index = idx;
      // Query column c + shift shows what match column c shows: a world point at azimuth a in
      // the match frame is at a - yaw in the query frame, so yaw = -shift sectors.
      const int sectors = static_cast<int>(desc.cols());
      match.yaw_rad = -2.0 * M_PI * shift / sectors;
      if (match.yaw_rad < -M_PI) match.yaw_rad += 2.0 * M_PI;
      if (match.yaw_rad > M_PI) match.yaw_rad -= 2.0 * M_PI;
    }
  }
  return match;
}

}  // namespace legofn
