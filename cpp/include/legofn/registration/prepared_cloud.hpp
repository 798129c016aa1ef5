#pragma once

#include <memory>
#include <vector>

#include "legofn/core/types.hpp"
#include "legofn/registration/covariance.hpp"
#include "legofn/registration/result.hpp"
#include "legofn/util/kdtree.hpp"

namespace legofn::registration {

/// A cloud ready for registration: downsampled, with its KD-tree and per-point covariances.
/// Build a target once and align many sources against it. Movable, not copyable.
class PreparedCloud {
 public:
  /// Validates (at least 10 finite points before and after downsampling, else InvalidInput),
  /// downsamples with options.downsampling_resolution_m and builds the tree; covariances from
  /// options.num_neighbors neighbours unless with_covariances is false (point-to-point ICP).
  PreparedCloud(const PointCloud& cloud, const RegistrationOptions& options,
                bool with_covariances = true);

  const PointCloud& points() const { return *points_; }
  const KdTree& tree() const { return *tree_; }
  /// Empty when built without covariances.
  const std::vector<PointCovariance>& covariances() const { return covariances_; }
  std::size_t size() const { return points_->size(); }

 private:
  std::unique_ptr<PointCloud> points_;  // on the heap: the tree keeps a pointer to it
  std::unique_ptr<KdTree> tree_;
  std::vector<PointCovariance> covariances_;
};

}  // namespace legofn::registration
