#include "legofn/loop_closure.hpp"

#include <chrono>
#include <cstdio>

#include "legofn/error.hpp"
#include "legofn/loop_detection.hpp"

namespace legofn {
namespace {

constexpr std::size_t kMinCloudPoints = 30;  // registration needs some structure on both sides

bool positive_definite(const Mat6& m) {
  return m.allFinite() && Eigen::LLT<Mat6>(m).info() == Eigen::Success;
}

std::string format(const char* fmt, double a, double b) {
  char buf[128];
  std::snprintf(buf, sizeof(buf), fmt, a, b);
  return buf;
}

}  // namespace

std::string LoopCloser::rejection(const registration::RegistrationResult& r,
                                  std::size_t source_size) const {
  const double inlier_ratio = static_cast<double>(r.num_inliers) / static_cast<double>(source_size);
  if (!r.converged) return "registration did not converge";
  if (r.fitness >= config_.fitness_gate_m2)
    return format("fitness %.3f m^2 >= gate %.3f", r.fitness, config_.fitness_gate_m2);
  if (inlier_ratio < config_.min_inlier_ratio)
    return format("inlier ratio %.2f < %.2f", inlier_ratio, config_.min_inlier_ratio);
  return "";
}

LoopConstraint LoopCloser::constraint(const registration::RegistrationResult& r, int query,
                                      int match) const {
  LoopConstraint c;
  c.query_keyframe = query;
  c.match_keyframe = match;
  c.T_match_query = r.T_target_source;
  if (config_.use_registration_information && positive_definite(r.information)) {
    c.information = r.information;
  } else {
    // LeGO-LOAM's loop noise: the fitness score as the variance of every component.
    c.information = Mat6::Identity() / std::max(r.fitness, 1e-4);
  }
  return c;
}

LoopCloser::LoopCloser(const LoopConfig& config, RegisterFn register_fn)
    : config_(config), register_(std::move(register_fn)) {
  if (!register_) throw InvalidInput("loop closure: no registration function");
  if (config_.search_radius_m <= 0.0 || config_.time_gap_s < 0.0 || config_.fitness_gate_m2 <= 0.0)
    throw InvalidInput("loop closure: search_radius_m and fitness_gate_m2 must be positive");
}

std::optional<LoopAttempt> LoopCloser::try_close(const std::vector<Keyframe>& keyframes,
                                                 int query) {
  const auto match =
      find_loop_candidate(keyframes, query, config_.search_radius_m, config_.time_gap_s);
  if (!match) return std::nullopt;
  const Keyframe& q = keyframes[static_cast<size_t>(query)];
  const Keyframe& m = keyframes[static_cast<size_t>(*match)];
  if (last_attempt_s_ && q.timestamp_s - *last_attempt_s_ < config_.min_interval_s)
    return std::nullopt;
  last_attempt_s_ = q.timestamp_s;

  const auto start = std::chrono::steady_clock::now();
  LoopAttempt attempt;
  LoopEvent& ev = attempt.event;
  ev.query_scan = q.scan_index;
  ev.match_scan = m.scan_index;
  ev.method = config_.method;

  // Target: the keyframes around the match, in the match's LiDAR frame; the guess is the
  // drifted estimate, which the registration corrects.
  const Pose T_match_world = m.T_world_lidar.inverse();
  const PointCloud target = merge_keyframes(
      keyframes, *match - config_.target_half_window, *match + config_.target_half_window,
      KeyframeCloud::kLoop, T_match_world, config_.target_voxel_m);
  registration::RegistrationOptions options;
  options.T_target_source_guess = T_match_world * q.T_world_lidar;
  options.max_correspondence_distance_m = config_.max_correspondence_distance_m;
  options.max_iterations = config_.max_iterations;
  options.downsampling_resolution_m = 0.0;  // both clouds are downsampled already

  if (q.loop_cloud.size() < kMinCloudPoints || target.size() < kMinCloudPoints) {
    ev.reason = "too few points in source or target";
  } else {
    try {
      const registration::RegistrationResult r = register_(q.loop_cloud, target, options);
      ev.fitness = r.fitness;
      ev.inliers = r.num_inliers;
      ev.reason = rejection(r, q.loop_cloud.size());
      ev.accepted = ev.reason.empty();
      if (ev.accepted) {
        ev.reason = format("fitness %.3f m^2 < gate %.3f", r.fitness, config_.fitness_gate_m2);
        attempt.constraint = constraint(r, query, *match);
      }
    } catch (const InvalidInput& e) {  // a degenerate cloud is a failed loop, not a failed run
      ev.reason = std::string("registration failed: ") + e.what();
    }
  }
  ev.time_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return attempt;
}

}  // namespace legofn
