// Faster_GICP (paper section 2.3 step 3): GICP with two acceptance-rejection filters.
//  1. Points: roughness lambda2/lambda0 (eq. 1) under a Gaussian target f with sigma (eq. 2) and
//     a uniform proposal g = 1/N' (eq. 3); with c = N'/sqrt(2 pi sigma) the ratio f/(c g) is
//     exp(-roughness^2 / (2 sigma^2)) and a point is kept when u <= f/(c g) (eq. 4).
//  2. Associations, every iteration: the Mahalanobis residual d_i (eq. 5) under a Gaussian with
//     sigma_d; an association is *rejected* when u_d <= f(d_i)/(c_d g), because small residuals
//     contribute little to the pose update.
// Both keep at least min_kept_fraction (the most useful of the rejected come back first), and
// the draws come from a counter-based generator: same seed, same result, any thread count.
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>

#include "registration/methods.hpp"
#include "registration/optimizer.hpp"

namespace legofn::registration::detail {

namespace {

/// Uniform [0, 1) from (seed, stream, index): SplitMix64 finaliser, no shared state.
double uniform01(std::uint64_t seed, std::uint64_t stream, std::uint64_t index) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream * 0x100000001B3ull + index + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

/// Acceptance ratio f/(c g) of eq. 4 for a value under a zero-mean Gaussian target.
double gaussian_ratio(double value, double sigma) {
  return std::exp(-value * value / (2.0 * sigma * sigma));
}

/// Re-admits rejected items, most preferred first, until `keep` holds at least `floor` of them.
template <class Better>
void apply_floor(std::vector<char>& keep, const std::vector<std::size_t>& candidates,
                 std::size_t floor, Better better) {
  std::size_t kept = 0;
  std::vector<std::size_t> rejected;
  for (std::size_t i : candidates) {
    if (keep[i])
      ++kept;
    else
      rejected.push_back(i);
  }
  if (kept >= floor) return;
  const std::size_t missing = std::min(floor - kept, rejected.size());
  std::partial_sort(rejected.begin(), rejected.begin() + static_cast<std::ptrdiff_t>(missing),
                    rejected.end(), better);
  for (std::size_t k = 0; k < missing; ++k) keep[rejected[k]] = 1;
}

}  // namespace

std::vector<std::size_t> planarity_filter(const LazyCovariances& covs, std::size_t size,
                                          const RegistrationOptions& options) {
  std::vector<char> keep(size, 0);
  for (std::size_t i = 0; i < size; ++i)
    keep[i] = uniform01(options.seed, 0, i) <=
              gaussian_ratio(covs[i].roughness, options.faster_gicp.sigma);
  std::vector<std::size_t> all(size);
  std::iota(all.begin(), all.end(), 0);
  const auto floor = static_cast<std::size_t>(
      std::ceil(options.faster_gicp.min_kept_fraction * static_cast<double>(size)));
  apply_floor(keep, all, floor, [&](std::size_t a, std::size_t b) {
    return covs[a].roughness < covs[b].roughness ||
           (covs[a].roughness == covs[b].roughness && a < b);
  });
  std::vector<std::size_t> kept;
  for (std::size_t i = 0; i < keep.size(); ++i)
    if (keep[i]) kept.push_back(i);
  return kept;
}

namespace {

struct FasterGicpProblem {
  const PreparedCloud& source;
  const PreparedCloud& target;
  const LazyCovariances& source_covs;
  LazyCovariances& target_covs;
  const RegistrationOptions& options;
  const std::vector<std::size_t>& points;  // source indices kept by filter 1
  NearestCache& nearest;                   // one slot per source point, the kept ones searched
  // Per kept point, refreshed by associate(): target match, residual metric, filter 2 decision.
  std::vector<std::size_t> match;
  std::vector<Mat3> metric;  // inverse residual covariance, source frame
  std::vector<Vec3> offset;  // residual rotated into the source frame
  std::vector<double> residual;
  std::vector<char> use;

  void associate(const Pose& T, int /*iteration*/, bool all) {
    const std::size_t n = points.size();
    if (match.size() != n) match.assign(n, target.size());
    metric.resize(n);
    offset.resize(n);
    residual.resize(n);
    use.assign(n, 0);
    if (nearest.size() != source.size()) nearest.reset(source.size(), target.size());
    const Mat3& R = T.linear();
    parallel_for(n, options.num_threads, [&](std::size_t k) {
      match[k] = nearest.update(points[k], T * source.points()[points[k]], target.tree(),
                                target.points(), options.max_correspondence_distance_m);
      use[k] = match[k] < target.size();
    });
    target_covs.require(match, options.num_threads);
    parallel_for(n, options.num_threads, [&](std::size_t k) {
      if (!use[k]) return;
      const std::size_t i = points[k];
      // In the source frame (see add_source_frame_term); the residual is frame-invariant.
      const Mat3 C =
          R.transpose() * target_covs[match[k]].covariance * R + source_covs[i].covariance;
      metric[k] = C.inverse();
      offset[k] = R.transpose() * (target.points()[match[k]] - T * source.points()[i]);
      residual[k] = offset[k].dot(metric[k] * offset[k]);  // eq. 5
    });
    if (all) return;
    std::vector<std::size_t> associated;
    for (std::size_t k = 0; k < n; ++k) {
      if (!use[k]) continue;
      associated.push_back(k);
      // One draw per association, kept across iterations: as the pose settles so does the
      // subset, and the iteration can converge.
      const double u = uniform01(options.seed, 1, points[k]);
      if (u <= gaussian_ratio(residual[k], options.faster_gicp.sigma_d)) use[k] = 0;
    }
    const auto floor = static_cast<std::size_t>(
        std::ceil(options.faster_gicp.min_kept_fraction * static_cast<double>(associated.size())));
    apply_floor(use, associated, floor, [&](std::size_t a, std::size_t b) {
      return residual[a] > residual[b] || (residual[a] == residual[b] && a < b);
    });
  }

  void linearize(std::size_t k, const Pose&, LinearSystem& acc) const {
    if (use[k]) add_source_frame_term(source.points()[points[k]], offset[k], metric[k], acc);
  }
};

}  // namespace

RegistrationResult align_faster_gicp(const PreparedCloud& source, const PreparedCloud& target,
                                     const LazyCovariances& source_covs,
                                     LazyCovariances& target_covs,
                                     const std::vector<std::size_t>& kept,
                                     const RegistrationOptions& options, bool refine,
                                     double handover_factor, NearestCache* nearest) {
  NearestCache own;
  FasterGicpProblem problem{
      source, target, source_covs, target_covs, options, kept, nearest != nullptr ? *nearest : own,
      {},     {},     {},          {},          {}};
  return gauss_newton(problem, problem.points.size(), options, /*filter=*/true, refine,
                      handover_factor);
}

}  // namespace legofn::registration::detail
