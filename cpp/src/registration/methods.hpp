#pragma once

#include <cstddef>
#include <vector>

#include "legofn/registration/covariance.hpp"
#include "legofn/registration/prepared_cloud.hpp"
#include "legofn/registration/result.hpp"

// One function per method, called by align() (which validates, prepares and scores the result).
// They fill T_target_source, converged, iterations and information.
namespace legofn::registration::detail {

class NearestCache;  // optimizer.hpp

RegistrationResult align_icp(const PreparedCloud& source, const PreparedCloud& target,
                             const RegistrationOptions& options);
RegistrationResult align_plane_icp(const PreparedCloud& source, const PreparedCloud& target,
                                   const RegistrationOptions& options);
/// GICP; the covariances are taken from the caches, computed for the matched points only.
/// nearest (optional, one slot per source point): in, an earlier stage's matches and their
/// certificates, which spare searches (exact either way); out, the last association's.
RegistrationResult align_gicp(const PreparedCloud& source, const PreparedCloud& target,
                              LazyCovariances& source_covs, LazyCovariances& target_covs,
                              const RegistrationOptions& options, NearestCache* nearest = nullptr);
/// Faster_GICP's first filter (eq. 1-4): indices of the source points kept for matching.
/// source_covs must hold every point's covariance (LazyCovariances::require_all).
std::vector<std::size_t> planarity_filter(const LazyCovariances& source_covs, std::size_t size,
                                          const RegistrationOptions& options);

/// GICP on the source points kept by planarity_filter, with the residual filter (eq. 5).
/// refine: once the filtered iterations converge, iterate on every association of the kept
/// points (standalone faster_gicp); fn skips it because NDT refines the result.
/// handover_factor: the filtered iterations end at steps this many times the thresholds.
/// nearest (optional): as for align_gicp, one slot per source point; only the kept points'
/// slots are searched. source_covs must cover the kept points; the target's are computed for
/// the matched points.
RegistrationResult align_faster_gicp(const PreparedCloud& source, const PreparedCloud& target,
                                     const LazyCovariances& source_covs,
                                     LazyCovariances& target_covs,
                                     const std::vector<std::size_t>& kept,
                                     const RegistrationOptions& options, bool refine,
                                     double handover_factor = 10.0,
                                     NearestCache* nearest = nullptr);

/// NDT of source_points against the target's voxel distributions (eq. 6-9).
RegistrationResult align_ndt(const PointCloud& source_points, const PreparedCloud& target,
                             const RegistrationOptions& options);

}  // namespace legofn::registration::detail
