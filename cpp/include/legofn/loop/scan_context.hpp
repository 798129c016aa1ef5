#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "legofn/core/types.hpp"

namespace legofn {

/// Scan Context place descriptor (Kim & Kim, IROS 2018), written from its paper: a polar grid
/// (rings x sectors) around the sensor holding the highest point of each bin. Used to find loop
/// candidates when drift is too large for a radius search around the estimated pose.
struct ScanContextConfig {
  int rings = 20;
  int sectors = 60;
  double max_radius_m = 60.0;
  double lidar_height_m = 2.0;   ///< added to z so bin values are heights above ground (>= 0)
  int ring_key_candidates = 10;  ///< nearest ring keys re-scored with the full descriptor
  double search_ratio = 0.1;     ///< fraction of sectors tried as yaw shift in both directions
};

struct ScanContextMatch {
  int index = -1;         ///< database entry, -1 when none
  double distance = 1.0;  ///< 0 = identical, 1 = unrelated (mean column cosine distance)
  double yaw_rad = 0.0;   ///< yaw of T_match_query: an initial guess for registration
};

/// Descriptor: rings x sectors matrix of max height, 0 for empty bins.
Eigen::MatrixXd make_scan_context(const PointCloud& points_lidar, const ScanContextConfig& config);

/// Rotation-invariant ring key: occupancy-weighted mean of each ring.
Eigen::VectorXd ring_key(const Eigen::MatrixXd& descriptor);

/// Column-shift-invariant distance between two descriptors; also returns the best shift.
double scan_context_distance(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, int* best_shift);

/// Keyframe descriptors in insertion order; queries exclude the most recent entries.
class ScanContextDatabase {
 public:
  explicit ScanContextDatabase(const ScanContextConfig& config = {}) : config_(config) {}

  /// Adds the descriptor of a keyframe (points in its LiDAR frame); returns its index.
  int add(const PointCloud& points_lidar);

  /// Best match among entries with index < max_index (the caller excludes recent keyframes).
  ScanContextMatch query(const PointCloud& points_lidar, int max_index) const;

  std::size_t size() const { return descriptors_.size(); }

 private:
  ScanContextMatch query_descriptor(const Eigen::MatrixXd& desc, int max_index) const;

  ScanContextConfig config_;
  std::vector<Eigen::MatrixXd> descriptors_;
  std::vector<Eigen::VectorXd> keys_;
};

}  // namespace legofn
