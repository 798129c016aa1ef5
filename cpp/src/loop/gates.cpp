#include <string>

#include "legofn/loop/closer.hpp"
#include "loop/overlap.hpp"
#include "util/format.hpp"

// The loop gates (stage 9): what a registered loop candidate must pass before it becomes a
// pose-graph factor, each returning a typed verdict.
namespace legofn {

using detail::format;
using detail::overlap_ratio;

std::string to_string(LoopRule rule) {
  switch (rule) {
    case LoopRule::kAccepted:
      return "accepted";
    case LoopRule::kTooFewPoints:
      return "too_few_points";
    case LoopRule::kRegistrationFailed:
      return "registration_failed";
    case LoopRule::kNotConverged:
      return "not_converged";
    case LoopRule::kFitness:
      return "fitness";
    case LoopRule::kInliers:
      return "inliers";
    case LoopRule::kOverlap:
      return "overlap";
    case LoopRule::kNotARevisit:
      return "not_a_revisit";
    case LoopRule::kSlid:
      return "slid";
    case LoopRule::kOdometry:
      return "odometry";
    case LoopRule::kAliasedPlace:
      return "aliased_place";
    case LoopRule::kAmbiguous:
      return "ambiguous";
    case LoopRule::kWrongBasin:
      return "wrong_basin";
  }
  return "unknown";
}

GateVerdict LoopCloser::rejection(const registration::RegistrationResult& r,
                                  std::size_t source_size, double overlap,
                                  double guess_correction_m) const {
  const double inlier_ratio = static_cast<double>(r.num_inliers) / static_cast<double>(source_size);
  if (!r.converged) return {LoopRule::kNotConverged, "registration did not converge"};
  if (r.fitness >= config_.fitness_gate_m2)
    return {LoopRule::kFitness,
            format("fitness %.3f m^2 >= gate %.3f", r.fitness, config_.fitness_gate_m2)};
  if (inlier_ratio < config_.min_inlier_ratio)
    return {LoopRule::kInliers,
            format("inlier ratio %.2f < %.2f", inlier_ratio, config_.min_inlier_ratio)};
  if (overlap < config_.min_overlap_ratio)
    return {LoopRule::kOverlap, format("overlap %.2f < %.2f", overlap, config_.min_overlap_ratio)};
  const double distance_m = r.T_target_source.translation().norm();
  if (distance_m > config_.max_loop_distance_m)
    return {LoopRule::kNotARevisit, format("not a revisit: scans %.2f m apart > %.2f m", distance_m,
                                           config_.max_loop_distance_m)};
  if (guess_correction_m > config_.max_guess_correction_m)
    return {LoopRule::kSlid,
            format("slid %.2f m from its guess > %.2f m (an alias of repeated structure)",
                   guess_correction_m, config_.max_guess_correction_m)};
  return {};
}

GateVerdict LoopCloser::ambiguity(const PointCloud& source, const PointCloud& target,
                                  const registration::RegistrationOptions& options,
                                  const registration::RegistrationResult& accepted,
                                  double overlap) const {
  const double s = config_.uniqueness_shift_m;
  if (s <= 0.0) return {};
  double best_overlap = 0.0, best_away_m = 0.0;
  for (const Vec3& shift : {Vec3(s, 0, 0), Vec3(-s, 0, 0), Vec3(0, s, 0), Vec3(0, -s, 0)}) {
    registration::RegistrationOptions o = options;
    o.T_target_source_guess = accepted.T_target_source;
    o.T_target_source_guess.translation() += shift;
    const registration::RegistrationResult r = register_(source, target, o);
    const double away_m =
        (r.T_target_source.translation() - accepted.T_target_source.translation()).norm();
    if (!r.converged || r.fitness >= config_.fitness_gate_m2 ||
        away_m < config_.uniqueness_distinct_m)
      continue;
    const double o2 = overlap_ratio(source, target, r.T_target_source, config_.overlap_distance_m);
    if (o2 > best_overlap) best_overlap = o2, best_away_m = away_m;
  }
  if (best_away_m <= 0.0 || best_overlap < config_.uniqueness_overlap_ratio * overlap) return {};
  const std::string fits = format("a fit %.2f m away has overlap %.2f", best_away_m, best_overlap) +
                           format(" (accepted %.2f)", overlap, 0.0);
  if (best_overlap > config_.uniqueness_wrong_basin_ratio * overlap)
    return {LoopRule::kWrongBasin, "wrong basin: " + fits};
  return {LoopRule::kAmbiguous, "ambiguous: " + fits};
}

}  // namespace legofn
