#include <string>

#include "legofn/core/error.hpp"
#include "legofn/registration/prepared_cloud.hpp"
#include "legofn/util/voxel_grid.hpp"

namespace legofn::registration {

namespace {

constexpr std::size_t kMinPoints = 10;
// Leaves of 32 points instead of the tree's default 10: registration's queries are mostly the
// 20 neighbours of a covariance, which a few large leaves serve with less descent and
// backtracking (kNN and the per-iteration nearest search both 5-8 % cheaper on KITTI and
// orchard pairs; 48 was slower again). Exact either way.
constexpr int kLeafSize = 32;

void check_cloud(const PointCloud& cloud, const char* stage) {
  if (cloud.size() < kMinPoints)
    throw InvalidInput("registration: the cloud has " + std::to_string(cloud.size()) + " points" +
                       stage + "; at least " + std::to_string(kMinPoints) + " are needed");
}

}  // namespace

PreparedCloud::PreparedCloud(const PointCloud& cloud, const RegistrationOptions& options,
                             bool with_covariances) {
  check_cloud(cloud, "");
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (!cloud[i].allFinite())
      throw InvalidInput("registration: point " + std::to_string(i) + " is not finite (NaN/inf)");
  points_ =
      std::make_unique<PointCloud>(voxel_downsample(cloud, options.downsampling_resolution_m));
  check_cloud(*points_, " after downsampling (resolution too coarse?)");
  tree_ = std::make_unique<KdTree>(*points_, kLeafSize);
  if (with_covariances)
    covariances_ =
        estimate_covariances(*points_, *tree_, options.num_neighbors, options.num_threads);
}

}  // namespace legofn::registration
