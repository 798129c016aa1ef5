#include <algorithm>
#include <cmath>
#include <exception>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "legofn/core/error.hpp"
#include "legofn/registration/align.hpp"
#include "registration/methods.hpp"
#include "registration/optimizer.hpp"

namespace legofn::registration {

namespace {

struct FitnessSum {
  double sq_dist = 0.0;
  std::size_t count = 0;
  void add(const FitnessSum& o) {
    sq_dist += o.sq_dist;
    count += o.count;
  }
};

/// num_inliers and fitness (mean squared inlier distance) of the final transform. nearest: the
/// method's last association (one slot per source point) or empty; its certificates spare most
/// searches, exactly.
void score(const PreparedCloud& source, const PreparedCloud& target, double max_dist_m,
           int num_threads, detail::NearestCache& nearest, RegistrationResult& result) {
  const double max_sq = max_dist_m * max_dist_m;
  const Pose& T = result.T_target_source;
  const bool cached = nearest.size() == source.size();
  const FitnessSum sum = detail::reduce_deterministic<FitnessSum>(
      source.size(), num_threads, [&](std::size_t i, FitnessSum& acc) {
        const Vec3 q = T * source.points()[i];
        std::size_t j = target.size();
        if (cached)
          j = nearest.update(i, q, target.tree(), target.points(), max_dist_m);
        else
          detail::nearest_warm_started(target.tree(), target.points(), q, max_sq, j);
        if (j < target.size()) {
          acc.sq_dist += (target.points()[j] - q).squaredNorm();
          ++acc.count;
        }
      });
  result.num_inliers = sum.count;
  result.fitness = sum.count > 0 ? sum.sq_dist / static_cast<double>(sum.count) : 0.0;
}

void require(bool ok, const std::string& what) {
  if (!ok) throw InvalidInput("registration options: " + what);
}

void validate(const RegistrationOptions& o) {
  require(o.T_target_source_guess.matrix().allFinite(), "the initial guess is not finite");
  require(o.max_correspondence_distance_m > 0.0, "max_correspondence_distance_m must be > 0");
  require(o.max_iterations >= 1, "max_iterations must be >= 1");
  require(o.num_neighbors >= 5, "num_neighbors must be >= 5");
  require(o.num_threads >= 1, "num_threads must be >= 1");
  require(o.translation_eps_m > 0.0 && o.rotation_eps_rad > 0.0, "eps must be > 0");
  require(o.faster_gicp.sigma > 0.0 && o.faster_gicp.sigma_d > 0.0, "sigma must be > 0");
  require(o.faster_gicp.min_kept_fraction > 0.0 && o.faster_gicp.min_kept_fraction <= 1.0,
          "min_kept_fraction must be in (0, 1]");
  require(o.ndt.resolution_m > 0.0, "ndt resolution_m must be > 0");
  require(o.ndt.min_points_per_cell >= 4, "ndt min_points_per_cell must be >= 4");
  require(o.ndt.outlier_ratio > 0.0 && o.ndt.outlier_ratio < 1.0, "outlier_ratio in (0, 1)");
  require(o.ndt.max_step_m > 0.0, "ndt max_step_m must be > 0");
  require(o.ndt.max_line_search_steps >= 1, "ndt max_line_search_steps must be >= 1");
}

bool needs_covariances(Method m) { return m != Method::kIcp && m != Method::kNdt; }

const std::vector<PointCovariance>* eager(const PreparedCloud& cloud) {
  return cloud.covariances().empty() ? nullptr : &cloud.covariances();
}

/// Runs the method; covariances missing from the prepared clouds are computed on demand.
RegistrationResult run(const PreparedCloud& source, const PreparedCloud& target, Method method,
                       const RegistrationOptions& options) {
  LazyCovariances source_covs(source.points(), source.tree(), options.num_neighbors, eager(source));
  LazyCovariances target_covs(target.points(), target.tree(), options.num_neighbors, eager(target));
  RegistrationResult result;
  detail::NearestCache nearest;  // the last association, when the method has one per point
  switch (method) {
    case Method::kIcp:
      result = detail::align_icp(source, target, options);
      break;
    case Method::kPlaneIcp:
      result = detail::align_plane_icp(source, target, options);
      break;
    case Method::kGicp:
      result = detail::align_gicp(source, target, source_covs, target_covs, options, &nearest);
      break;
    case Method::kFasterGicp: {
      source_covs.require_all(options.num_threads);
      const auto kept = detail::planarity_filter(source_covs, source.size(), options);
      result = detail::align_faster_gicp(source, target, source_covs, target_covs, kept, options,
                                         /*refine=*/true, 10.0, &nearest);
      break;
    }
    case Method::kNdt:
      result = detail::align_ndt(source.points(), target, options);
      break;
    case Method::kFn: {
      // The paper's loop registration: the filtered GICP brings the pose into NDT's basin, NDT
      // on the voxel distributions refines it (section 2.3 steps 3 and 4). NDT scores the
      // filtered source too: the first filter's points serve both steps.
      source_covs.require_all(options.num_threads);
      const auto kept = detail::planarity_filter(source_covs, source.size(), options);
      // With the polish, the filtered phase hands over at 10 cm / 0.1 rad (1000x the default
      // thresholds): NDT's Newton steps are cheaper than GICP iterations and the polish settles
      // the last digits either way (the same end point as 10x, on 27 pairs, in less time).
      const double handover = options.fn.gicp_polish ? 1000.0 : 10.0;
      const RegistrationResult coarse =
          detail::align_faster_gicp(source, target, source_covs, target_covs, kept, options,
                                    /*refine=*/false, handover, &nearest);
      RegistrationOptions fine_options = options;
      fine_options.T_target_source_guess = coarse.T_target_source;
      if (options.fn.gicp_polish) {
        // NDT only has to bring the pose into the polish's quadratic range: 10x the thresholds.
        fine_options.translation_eps_m *= 10.0;
        fine_options.rotation_eps_rad *= 10.0;
      }
      PointCloud filtered;
      filtered.reserve(kept.size());
      for (std::size_t i : kept) filtered.push_back(source.points()[i]);
      result = detail::align_ndt(filtered, target, fine_options);
      result.iterations += coarse.iterations;
      if (options.fn.gicp_polish) {
        // Engineering choice (FnOptions): GICP on every source point from NDT's result. The
        // information stays NDT's Hessian, the weight the loop closure has always received.
        RegistrationOptions polish_options = options;
        polish_options.T_target_source_guess = result.T_target_source;
        // The coarse stage's certified matches spare most of the polish's first searches.
        const RegistrationResult polished =
            detail::align_gicp(source, target, source_covs, target_covs, polish_options, &nearest);
        result.T_target_source = polished.T_target_source;
        // The polish's own flag, on purpose: at the loop's 2 m gate it fails to converge on
        // 7-18 % of the candidates, mostly good fits (0.01-0.07 m off), but accepting a
        // stalled polish near a converged NDT also admitted a wrong loop (scene3-short seed 1,
        // 0.53 m off: NDT in a wrong basin) and did not lower scene3's ATE (0.076 either way).
        result.converged = polished.converged;
        result.iterations += polished.iterations;
      }
      break;
    }
  }
  score(source, target, options.max_correspondence_distance_m, options.num_threads, nearest,
        result);
  return result;
}

/// Source and target are independent: with two or more threads each is prepared on its own
/// half of them, since downsampling and the tree build are serial.
std::pair<PreparedCloud, PreparedCloud> prepare(const PointCloud& source, const PointCloud& target,
                                                const RegistrationOptions& options,
                                                bool source_covs, bool target_covs) {
  if (options.num_threads < 2)
    return {PreparedCloud(source, options, source_covs),
            PreparedCloud(target, options, target_covs)};
  RegistrationOptions half = options;
  half.num_threads = std::max(1, options.num_threads / 2);
  std::optional<PreparedCloud> prepared[2];
  std::exception_ptr error[2];
#pragma omp parallel for num_threads(2) schedule(static, 1)
  for (int c = 0; c < 2; ++c) {
    try {
      prepared[c].emplace(c == 0 ? source : target, half, c == 0 ? source_covs : target_covs);
    } catch (...) {
      error[c] = std::current_exception();  // exceptions must not leave an OpenMP region
    }
  }
  for (const auto& e : error)
    if (e) std::rethrow_exception(e);
  return {std::move(*prepared[0]), std::move(*prepared[1])};
}

}  // namespace

Method method_from_string(const std::string& name) {
  if (name == "icp") return Method::kIcp;
  if (name == "plane_icp") return Method::kPlaneIcp;
  if (name == "gicp") return Method::kGicp;
  if (name == "faster_gicp") return Method::kFasterGicp;
  if (name == "ndt") return Method::kNdt;
  if (name == "fn") return Method::kFn;
  throw InvalidInput("unknown registration method '" + name +
                     "' (expected icp, plane_icp, gicp, faster_gicp, ndt or fn)");
}

std::string to_string(Method method) {
  switch (method) {
    case Method::kIcp:
      return "icp";
    case Method::kPlaneIcp:
      return "plane_icp";
    case Method::kGicp:
      return "gicp";
    case Method::kFasterGicp:
      return "faster_gicp";
    case Method::kNdt:
      return "ndt";
    case Method::kFn:
      return "fn";
  }
  return "unknown";
}

RegistrationResult align(const PointCloud& source, const PointCloud& target, Method method,
                         const RegistrationOptions& options) {
  validate(options);
  // The GICP family computes covariances on demand, with every thread (faster_gicp and fn all
  // of the source's, for the filter, the target's for the matched points); plane_icp reads
  // every target normal.
  const bool plane = method == Method::kPlaneIcp;
  const auto [prepared_source, prepared_target] = prepare(source, target, options, plane, plane);
  return run(prepared_source, prepared_target, method, options);
}

RegistrationResult align(const PreparedCloud& source, const PreparedCloud& target, Method method,
                         const RegistrationOptions& options) {
  validate(options);
  if (needs_covariances(method) && (source.covariances().empty() || target.covariances().empty()))
    throw InvalidInput("registration: " + to_string(method) +
                       " needs clouds prepared with covariances");
  return run(source, target, method, options);
}

}  // namespace legofn::registration
