#include "legofn/loop/closer.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>

#include <Eigen/Eigenvalues>

#include "legofn/core/error.hpp"
#include "legofn/loop/agreement.hpp"
#include "legofn/loop/candidates.hpp"
#include "legofn/util/kdtree.hpp"
#include "loop/overlap.hpp"
#include "util/format.hpp"

namespace legofn {
namespace {

constexpr std::size_t kMinCloudPoints = 30;  // registration needs some structure on both sides

bool positive_definite(const Mat6& m) {
  return m.allFinite() && Eigen::LLT<Mat6>(m).info() == Eigen::Success;
}

using detail::format;
using detail::overlap_ratio;

}  // namespace

LoopConstraint LoopCloser::constraint(const registration::RegistrationResult& r, int query,
                                      int match) const {
  LoopConstraint c;
  c.query_keyframe = query;
  c.match_keyframe = match;
  c.T_match_query = r.T_target_source;
  if (config_.use_registration_information && positive_definite(r.information)) {
    c.information = r.information;
    // Largest eigenvalue of each block = information of its most certain direction.
    const auto most_certain = [&](int block) {
      const Eigen::SelfAdjointEigenSolver<Mat3> eig(r.information.block<3, 3>(block, block));
      return eig.eigenvalues().maxCoeff();
    };
    double scale = 1.0;
    const double sr = config_.information_min_sigma_rotation_rad;
    const double st = config_.information_min_sigma_translation_m;
    if (sr > 0.0) scale = std::min(scale, 1.0 / (sr * sr * most_certain(0)));
    if (st > 0.0) scale = std::min(scale, 1.0 / (st * st * most_certain(3)));
    c.information *= scale;
  } else {
    // LeGO-LOAM's loop noise: the fitness score as the variance of every component.
    c.information = Mat6::Identity() / std::max(r.fitness, 1e-4);
  }
  return c;
}

LoopCloser::LoopCloser(const LoopConfig& config, RegisterFn register_fn)
    : config_(config), register_(std::move(register_fn)), descriptors_(config.scan_context) {
  if (!register_) throw InvalidInput("loop closure: no registration function");
  if (config_.search_radius_m <= 0.0 || config_.time_gap_s < 0.0 || config_.fitness_gate_m2 <= 0.0)
    throw InvalidInput("loop closure: search_radius_m and fitness_gate_m2 must be positive");
  if (config_.information_min_sigma_translation_m < 0.0 ||
      config_.information_min_sigma_rotation_rad < 0.0)
    throw InvalidInput("loop closure: information_min_sigma_* must be >= 0");
  if (config_.agreement_allowance_m < 0.0 || config_.agreement_drift_ratio < 0.0 ||
      config_.agreement_weak_drift_ratio < 0.0)
    throw InvalidInput(
        "loop closure: agreement_allowance_m and agreement_*drift_ratio must be >= 0");
  if (config_.uniqueness_shift_m < 0.0 || config_.uniqueness_distinct_m < 0.0 ||
      config_.uniqueness_overlap_ratio < 0.0 || config_.uniqueness_wrong_basin_ratio < 0.0)
    throw InvalidInput("loop closure: uniqueness_* must be >= 0");
  if (config_.heading_allowance_rad < 0.0 || config_.heading_drift_rad_per_m < 0.0 ||
      config_.heading_pivot_radius_m < 0.0)
    throw InvalidInput(
        "loop closure: heading_allowance_rad, heading_drift_rad_per_m and "
        "heading_pivot_radius_m must be >= 0");
  if (config_.max_guess_correction_m <= 0.0)
    throw InvalidInput("loop closure: max_guess_correction_m must be positive");
}

std::vector<LoopCloser::Candidate> LoopCloser::find_candidates(
    const std::vector<Keyframe>& keyframes, int query) {
  std::vector<Candidate> out;
  const Keyframe& q = keyframes[static_cast<size_t>(query)];
  if (config_.candidates != LoopCandidates::kDescriptor) {
    if (auto match =
            find_loop_candidate(keyframes, query, config_.search_radius_m, config_.time_gap_s)) {
      Candidate c;
      c.match = *match;
      c.source = "distance";
      // The drifted estimate is the guess, which the registration corrects.
      c.T_match_query_guess =
          keyframes[static_cast<size_t>(*match)].T_world_lidar.inverse() * q.T_world_lidar;
      out.push_back(c);
    }
  }
  if (config_.candidates != LoopCandidates::kDistance) {
    // Every keyframe gets its descriptor, in order, so database index = keyframe index.
    while (descriptors_.size() <= static_cast<std::size_t>(query))
      descriptors_.add(keyframes[descriptors_.size()].loop_cloud);
    // Keyframes are in time order: the first `older` of them are beyond the time gap.
    int older = 0;
    while (older < query &&
           q.timestamp_s - keyframes[static_cast<size_t>(older)].timestamp_s > config_.time_gap_s)
      ++older;
    const ScanContextMatch m = descriptors_.query(q.loop_cloud, older);
    const bool duplicate = !out.empty() && out.front().match == m.index;
    if (m.index >= 0 && m.distance <= config_.descriptor_max_distance && !duplicate) {
      Candidate c;
      c.match = m.index;
      c.source = "descriptor";
      c.descriptor_distance = m.distance;
      // Same place, so no translation; the descriptor's column shift gives the heading.
      c.T_match_query_guess = Pose(Eigen::AngleAxisd(m.yaw_rad, Vec3::UnitZ()));
      out.push_back(c);
    }
  }
  return out;
}

std::vector<LoopAttempt> LoopCloser::try_close(const std::vector<Keyframe>& keyframes, int query) {
  if (query < 0 || query >= static_cast<int>(keyframes.size()))
    throw InvalidInput("loop closure: query keyframe out of range");
  const std::vector<Candidate> candidates = find_candidates(keyframes, query);
  const Keyframe& q = keyframes[static_cast<size_t>(query)];
  if (candidates.empty() ||
      (last_attempt_s_ && q.timestamp_s - *last_attempt_s_ < config_.min_interval_s))
    return {};
  last_attempt_s_ = q.timestamp_s;
  std::vector<LoopAttempt> attempts;
  for (const Candidate& c : candidates) {
    // A place whose sub-map already gave two fits as good (ambiguous) is aliased for every
    // query: the four re-runs of one loop can miss the second fit, the place does not change.
    int aliased = -1;
    for (const int a : aliased_matches_)
      if (std::abs(a - c.match) <= config_.target_half_window) aliased = a;
    attempts.push_back(register_candidate(keyframes, query, c, aliased));
    LoopAttempt& a = attempts.back();
    if (a.ambiguous) aliased_matches_.push_back(c.match);
    if (a.constraint && !a.constraint->heading_released.empty()) {
      // A pivot loop stands only with a second one that makes the same correction.
      const PivotClaim claim{
          q.timestamp_s, q.T_world_lidar,
          keyframes[static_cast<size_t>(c.match)].T_world_lidar * a.constraint->T_match_query};
      if (!confirms(claim)) {
        pending_ = claim;
        a.constraint.reset();
        a.event.accepted = false;
        a.event.information = Mat6::Zero();
        a.event.reason = "unconfirmed, waits for a second loop: " + a.event.reason;
        continue;
      }
      a.event.reason += "; confirmed by a second loop";
    }
    if (a.event.accepted) {
      pending_.reset();  // the estimates it was judged against are about to change
      break;
    }
  }
  return attempts;
}

bool LoopCloser::confirms(const PivotClaim& claim) const {
  if (!pending_ || claim.timestamp_s - pending_->timestamp_s > config_.time_gap_s) return false;
  // The pending correction, applied to this query's estimate, against this loop's claim.
  const Pose predicted =
      pending_->T_world_query_loop * pending_->T_world_query.inverse() * claim.T_world_query;
  const Pose diff = predicted.inverse() * claim.T_world_query_loop;
  return diff.translation().norm() <= config_.agreement_allowance_m &&
         Eigen::AngleAxisd(diff.linear()).angle() <= config_.heading_allowance_rad;
}

LoopAttempt LoopCloser::register_candidate(const std::vector<Keyframe>& keyframes, int query,
                                           const Candidate& candidate, int aliased) const {
  const auto start = std::chrono::steady_clock::now();
  const Keyframe& q = keyframes[static_cast<size_t>(query)];
  const Keyframe& m = keyframes[static_cast<size_t>(candidate.match)];
  LoopAttempt attempt;
  LoopEvent& ev = attempt.event;
  ev.query_scan = q.scan_index;
  ev.match_scan = m.scan_index;
  ev.method = to_string(config_.method);
  ev.candidate = candidate.source;
  const std::string tag = candidate.source == "descriptor"
                              ? format("descriptor %.3f: ", candidate.descriptor_distance, 0.0)
                              : std::string("distance: ");

  // Target: the keyframes around the match, in the match's LiDAR frame, but only those older
  // than the time gap: a window reaching the query (few keyframes over the gap, e.g. after a
  // stop) would hold the query's own cloud at its drifted pose, and the registration would
  // confirm the drift.
  int newest = candidate.match + config_.target_half_window;
  while (newest > candidate.match &&
         (newest >= static_cast<int>(keyframes.size()) ||
          q.timestamp_s - keyframes[static_cast<size_t>(newest)].timestamp_s < config_.time_gap_s))
    --newest;
  const Pose T_match_world = m.T_world_lidar.inverse();
  const PointCloud target =
      merge_keyframes(keyframes, candidate.match - config_.target_half_window, newest,
                      KeyframeCloud::kLoop, T_match_world, config_.target_voxel_m);
  registration::RegistrationOptions options;
  options.T_target_source_guess = candidate.T_match_query_guess;
  options.max_correspondence_distance_m = config_.max_correspondence_distance_m;
  options.max_iterations = config_.max_iterations;
  options.fn.gicp_polish = config_.fn_gicp_polish;
  options.downsampling_resolution_m = 0.0;  // both clouds are downsampled already

  if (q.loop_cloud.size() < kMinCloudPoints || target.size() < kMinCloudPoints) {
    ev.rule = LoopRule::kTooFewPoints;
    ev.reason = tag + "too few points in source or target";
  } else {
    try {
      const registration::RegistrationResult r = register_(q.loop_cloud, target, options);
      ev.fitness = r.fitness;
      ev.inliers = r.num_inliers;
      ev.T_match_query = r.T_target_source;
      const double overlap =
          overlap_ratio(q.loop_cloud, target, r.T_target_source, config_.overlap_distance_m);
      const double guess_correction_m =
          (candidate.T_match_query_guess.inverse() * r.T_target_source).translation().norm();
      GateVerdict verdict = rejection(r, q.loop_cloud.size(), overlap, guess_correction_m);
      LoopAgreement agreement;
      if (verdict.passed()) {
        agreement =
            agreement_with_odometry(keyframes, candidate.match, query, r.T_target_source, config_);
        if (!agreement.agrees) verdict = {LoopRule::kOdometry, agreement.reason};
      }
      if (verdict.passed() && aliased >= 0)
        verdict = {LoopRule::kAliasedPlace,
                   format("ambiguous place: keyframe %.0f, %.0f keyframes away, had two fits",
                          static_cast<double>(keyframes[static_cast<size_t>(aliased)].scan_index),
                          static_cast<double>(std::abs(aliased - candidate.match)))};
      if (verdict.passed()) {
        verdict = ambiguity(q.loop_cloud, target, options, r, overlap);
        attempt.ambiguous = verdict.rule == LoopRule::kAmbiguous;
      }
      ev.rule = verdict.rule;
      ev.reason = verdict.detail;
      ev.accepted = verdict.passed();
      if (ev.accepted) {
        ev.reason = format("fitness %.3f m^2 < gate %.3f", r.fitness, config_.fitness_gate_m2) +
                    format(", overlap %.2f >= %.2f", overlap, config_.min_overlap_ratio) + ", " +
                    agreement.reason;
        attempt.constraint = constraint(r, query, candidate.match);
        attempt.constraint->heading_released = agreement.released;
        ev.information = attempt.constraint->information;
      }
      ev.reason = tag + ev.reason;
    } catch (const InvalidInput& e) {  // a degenerate cloud is a failed loop, not a failed run
      ev.rule = LoopRule::kRegistrationFailed;
      ev.reason = tag + "registration failed: " + e.what();
    }
  }
  ev.time_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return attempt;
}

}  // namespace legofn
