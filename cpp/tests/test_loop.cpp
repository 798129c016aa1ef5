#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "legofn/core/error.hpp"
#include "legofn/loop/candidates.hpp"
#include "legofn/loop/closer.hpp"

namespace legofn {
namespace {

/// One keyframe per metre (and per second) around a circle of the given radius, then one more
/// lap's start: the robot revisits keyframe 0 at the end.
std::vector<Keyframe> circle_keyframes(double radius_m, int count) {
  std::vector<Keyframe> kfs(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) {
    const double a = i / radius_m;  // 1 m of arc per keyframe
    kfs[i].scan_index = 10 * i;
    kfs[i].timestamp_s = i;
    kfs[i].T_world_lidar.linear() =
        Eigen::AngleAxisd(a + M_PI / 2, Vec3::UnitZ()).toRotationMatrix();
    kfs[i].T_world_lidar.translation() = Vec3(radius_m * std::cos(a), radius_m * std::sin(a), 0);
  }
  return kfs;
}

TEST(LoopDetection, FindsTheRevisitNotTheRecentNeighbour) {
  const double r = 20.0;
  const int lap = static_cast<int>(std::round(2 * M_PI * r));  // keyframes per lap
  auto kfs = circle_keyframes(r, lap + 3);
  // Drift: the revisit is estimated 2.5 m off, still within the 7 m radius.
  for (int i = lap; i < lap + 3; ++i) kfs[i].T_world_lidar.translation() += Vec3(0, 2.5, 0);
  const auto match = find_loop_candidate(kfs, lap + 2, 7.0, 30.0);
  ASSERT_TRUE(match.has_value());
  EXPECT_LE(*match, 5);  // the first lap, not keyframes lap, lap + 1 one metre away
  EXPECT_GE(*match, 0);
}

TEST(LoopDetection, NoCandidateBeforeTheTimeGapOrOutsideTheRadius) {
  const auto kfs = circle_keyframes(20.0, 40);  // less than a lap: nothing old is near
  EXPECT_FALSE(find_loop_candidate(kfs, 39, 7.0, 30.0).has_value());
  EXPECT_FALSE(find_loop_candidate(kfs, 5, 7.0, 30.0).has_value());  // all within the time gap
  EXPECT_THROW(find_loop_candidate(kfs, 40, 7.0, 30.0), InvalidInput);
}

/// Random structure; each keyframe sees the points within 15 m, in its own (true) frame.
struct World {
  PointCloud points;
  std::vector<Pose> truth;
};

std::vector<Keyframe> observed_keyframes(const World& w) {
  std::vector<Keyframe> kfs(w.truth.size());
  for (size_t i = 0; i < w.truth.size(); ++i) {
    kfs[i].scan_index = static_cast<int>(i);
    kfs[i].timestamp_s = static_cast<double>(i);
    kfs[i].T_world_lidar = w.truth[i];
    for (const Vec3& p : w.points)
      if ((p - w.truth[i].translation()).norm() < 15.0)
        kfs[i].loop_cloud.push_back(w.truth[i].inverse() * p);
  }
  return kfs;
}

/// 400 random points in a 60 m square, 6 m thick, seen from a circle of radius 8 m over 55
/// keyframes: the query (the last) revisits the first keyframes after more than the time gap.
World scattered_world_on_circle() {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-30.0, 30.0);
  World w;
  for (int i = 0; i < 400; ++i) w.points.push_back(Vec3(u(rng), u(rng), 0.1 * u(rng)));
  for (const auto& kf : circle_keyframes(8.0, 55)) w.truth.push_back(kf.T_world_lidar);
  return w;
}

double mean_sq_nn(const PointCloud& source, const PointCloud& target, const Pose& T) {
  double sum = 0.0;
  for (const Vec3& p : source) {
    double best = std::numeric_limits<double>::max();
    for (const Vec3& q : target) best = std::min(best, (T * p - q).squaredNorm());
    sum += best;
  }
  return sum / static_cast<double>(source.size());
}

TEST(LoopCloser, RegistersAgainstTargetSubMapAndGatesOnFitness) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-30.0, 30.0);
  World w;
  for (int i = 0; i < 400; ++i) w.points.push_back(Vec3(u(rng), u(rng), 0.1 * u(rng)));
  const auto circle = circle_keyframes(8.0, 55);  // revisit after ~50 s
  for (const auto& kf : circle) w.truth.push_back(kf.T_world_lidar);
  auto kfs = observed_keyframes(w);
  const int query = static_cast<int>(kfs.size()) - 1;
  kfs[query].T_world_lidar.translation() += Vec3(1.5, -1.0, 0.0);  // drifted estimate

  // Test double: "registration" that knows the true answer and scores it honestly against the
  // target it was given, so a target built in the wrong frame fails the gate.
  Pose T_true;
  int calls = 0;
  RegisterFn oracle = [&](const PointCloud& src, const PointCloud& tgt,
                          const registration::RegistrationOptions& opt) {
    ++calls;
    registration::RegistrationResult r;
    r.converged = true;
    r.T_target_source = T_true;
    r.fitness = mean_sq_nn(src, tgt, T_true);
    r.num_inliers = src.size();
    EXPECT_GT((opt.T_target_source_guess.translation() - T_true.translation()).norm(), 1.0);
    return r;
  };
  LoopConfig config;
  config.time_gap_s = 30.0;
  config.target_voxel_m = 0.0;
  LoopCloser closer(config, oracle);
  const auto match = find_loop_candidate(kfs, query, config.search_radius_m, config.time_gap_s);
  ASSERT_TRUE(match.has_value());
  T_true = w.truth[*match].inverse() * w.truth[query];
  const auto attempts = closer.try_close(kfs, query);
  const int calls_first = calls;  // the registration and the uniqueness test's re-runs
  ASSERT_EQ(attempts.size(), 1u);
  const LoopAttempt& attempt = attempts.front();
  EXPECT_TRUE(attempt.event.accepted) << attempt.event.reason;
  EXPECT_EQ(attempt.event.candidate, "distance");
  ASSERT_TRUE(attempt.constraint.has_value());
  EXPECT_EQ(attempt.constraint->match_keyframe, *match);
  EXPECT_TRUE(attempt.constraint->T_match_query.isApprox(T_true));
  EXPECT_EQ(attempt.event.query_scan, query);

  // Within min_interval_s of the last attempt: no new attempt.
  EXPECT_TRUE(closer.try_close(kfs, query).empty());
  EXPECT_EQ(calls, calls_first);

  // A wrong answer scores a high fitness and is rejected, with the reason.
  LoopCloser closer2(config, oracle);
  T_true.translation() += Vec3(3.0, 0.0, 0.0);
  const auto bad = closer2.try_close(kfs, query);
  ASSERT_EQ(bad.size(), 1u);
  EXPECT_FALSE(bad.front().event.accepted);
  EXPECT_FALSE(bad.front().constraint.has_value());
  EXPECT_NE(bad.front().event.reason.find("fitness"), std::string::npos);
}

TEST(LoopCloser, OdometryAgreementRejectsAWildlyWrongRegistration) {
  const World w = scattered_world_on_circle();
  const auto kfs = observed_keyframes(w);
  const int query = static_cast<int>(kfs.size()) - 1;
  // A registration that claims a perfect fit 15 m away from where odometry puts the query
  // (about 50 m travelled since the match: 1 m + 2% = 2 m allowed).
  Pose T_claimed = Pose::Identity();
  RegisterFn liar = [&](const PointCloud& src, const PointCloud&,
                        const registration::RegistrationOptions& opt) {
    registration::RegistrationResult r;
    r.converged = true;
    T_claimed = opt.T_target_source_guess;
    T_claimed.translation() += Vec3(0.0, 15.0, 0.0);
    r.T_target_source = T_claimed;
    r.fitness = 0.01;
    r.num_inliers = src.size();
    return r;
  };
  LoopConfig config;
  // The liar's claim is judged by odometry agreement alone.
  config.min_overlap_ratio = 0.0;
  config.max_loop_distance_m = 100.0;
  config.max_guess_correction_m = 100.0;
  LoopCloser closer(config, liar);
  const auto attempts = closer.try_close(kfs, query);
  ASSERT_EQ(attempts.size(), 1u);
  EXPECT_FALSE(attempts.front().event.accepted);
  EXPECT_FALSE(attempts.front().constraint.has_value());
  EXPECT_NE(attempts.front().event.reason.find("odometry"), std::string::npos)
      << attempts.front().event.reason;

  // A looser allowance (the drift odometry could have) lets the same claim through.
  config.agreement_allowance_m = 0.0;
  config.agreement_drift_ratio = 0.35;  // 17.5 m allowed: the 15 m claim passes
  LoopCloser lenient(config, liar);
  const auto ok = lenient.try_close(kfs, query);
  ASSERT_EQ(ok.size(), 1u);
  EXPECT_TRUE(ok.front().event.accepted) << ok.front().event.reason;
}

TEST(LoopCloser, DescriptorFindsTheRevisitUnderDriftBeyondTheRadius) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-40.0, 40.0);
  World w;
  for (int i = 0; i < 4000; ++i) w.points.push_back(Vec3(u(rng), u(rng), 0.05 * u(rng)));
  const double radius_m = 20.0;
  const int lap = static_cast<int>(std::round(2 * M_PI * radius_m));
  for (const auto& kf : circle_keyframes(radius_m, lap + 3)) w.truth.push_back(kf.T_world_lidar);
  const int query = lap + 2;
  // The robot turned on the spot before the revisit: the descriptor has to find the heading.
  const double turn_rad = 1.2;
  w.truth[query].linear() =
      w.truth[query].linear() * Eigen::AngleAxisd(turn_rad, Vec3::UnitZ()).toRotationMatrix();
  auto kfs = observed_keyframes(w);
  // Drift: 9 m outwards, beyond the 7 m radius from every keyframe of the first lap.
  kfs[query].T_world_lidar.translation() *= (radius_m + 9.0) / radius_m;
  LoopConfig config;
  ASSERT_FALSE(
      find_loop_candidate(kfs, query, config.search_radius_m, config.time_gap_s).has_value());
  config.target_voxel_m = 0.0;
  config.agreement_drift_ratio = 0.1;  // 9 m over ~130 m: a drift beyond the default 2%

  // The true revisit: the first-lap keyframe nearest to the query's true position.
  int match = 0;
  for (int i = 0; i < 10; ++i)
    if ((w.truth[i].translation() - w.truth[query].translation()).norm() <
        (w.truth[match].translation() - w.truth[query].translation()).norm())
      match = i;
  // Oracle registration: the true answer, scored honestly against the target it was given
  // (a target around the wrong keyframe fails the fitness gate).
  std::vector<Pose> guesses;  // the first is the candidate's; then the uniqueness re-runs
  RegisterFn oracle = [&](const PointCloud& src, const PointCloud& tgt,
                          const registration::RegistrationOptions& opt) {
    guesses.push_back(opt.T_target_source_guess);
    registration::RegistrationResult r;
    r.converged = true;
    r.T_target_source = w.truth[match].inverse() * w.truth[query];
    r.fitness = mean_sq_nn(src, tgt, r.T_target_source);
    r.num_inliers = src.size();
    return r;
  };
  config.candidates = LoopCandidates::kDistance;
  EXPECT_TRUE(LoopCloser(config, oracle).try_close(kfs, query).empty());

  for (const LoopCandidates candidates : {LoopCandidates::kDescriptor, LoopCandidates::kBoth}) {
    config.candidates = candidates;
    LoopCloser closer(config, oracle);
    guesses.clear();
    const auto attempts = closer.try_close(kfs, query);
    ASSERT_EQ(attempts.size(), 1u) << to_string(candidates);
    ASSERT_FALSE(guesses.empty());
    const Pose guess = guesses.front();
    const LoopEvent& ev = attempts.front().event;
    EXPECT_EQ(ev.candidate, "descriptor");
    EXPECT_EQ(ev.match_scan, match) << ev.reason;
    EXPECT_TRUE(ev.accepted) << ev.reason;
    // The guess: no translation, the heading from the descriptor's column shift.
    EXPECT_LT(guess.translation().norm(), 1e-9);
    const Pose T_true = w.truth[match].inverse() * w.truth[query];
    const double heading_error_rad =
        Eigen::AngleAxisd(guess.linear().transpose() * T_true.linear()).angle();
    EXPECT_LT(heading_error_rad, 0.15);  // one 6-degree sector plus the 1 m of arc
  }
}

TEST(LoopCloser, OverconfidentRegistrationInformationIsScaledToTheSigmaFloor) {
  const World w = scattered_world_on_circle();
  const auto kfs = observed_keyframes(w);
  const int query = static_cast<int>(kfs.size()) - 1;
  const auto match = find_loop_candidate(kfs, query, 7.0, 30.0);
  ASSERT_TRUE(match.has_value());
  const Pose T_true = w.truth[*match].inverse() * w.truth[query];
  // A point-to-plane Hessian: sharp across (x) and in yaw, weak along the aisle (y).
  Mat6 hessian = Mat6::Zero();
  hessian.diagonal() << 4e6, 4e6, 1e8, 4e5, 4e2, 1e5;
  Mat6 information = hessian;
  RegisterFn oracle = [&](const PointCloud& src, const PointCloud& tgt,
                          const registration::RegistrationOptions&) {
    registration::RegistrationResult r;
    r.converged = true;
    r.T_target_source = T_true;
    r.fitness = mean_sq_nn(src, tgt, T_true);
    r.num_inliers = src.size();
    r.information = information;
    return r;
  };
  LoopConfig config;
  config.target_voxel_m = 0.0;
  const auto closed = [&] {
    LoopCloser closer(config, oracle);
    const auto attempts = closer.try_close(kfs, query);
    EXPECT_EQ(attempts.size(), 1u);
    EXPECT_TRUE(attempts.front().constraint.has_value()) << attempts.front().event.reason;
    return attempts.front().constraint->information;
  };
  // Scaled as a whole, so that the most certain direction (yaw, 1e8) has the rotation floor.
  const double sr = config.information_min_sigma_rotation_rad;
  Mat6 got = closed();
  EXPECT_NEAR(got(2, 2), 1.0 / (sr * sr), 1e-6 / (sr * sr));
  EXPECT_NEAR(got(4, 4) / got(3, 3), 1e-3, 1e-12);  // the shape is kept
  // Translation limits when it is the more certain block.
  information.diagonal() << 1e3, 1e3, 1e3, 1e7, 1e4, 4e6;
  const double st = config.information_min_sigma_translation_m;
  got = closed();
  EXPECT_NEAR(got(3, 3), 1.0 / (st * st), 1e-6 / (st * st));
  // Already below the floors: used as is; floors of 0: the raw Hessian.
  information = Mat6::Identity() * 10.0;
  EXPECT_TRUE(closed().isApprox(information));
  config.information_min_sigma_rotation_rad = config.information_min_sigma_translation_m = 0.0;
  information = hessian;
  EXPECT_TRUE(closed().isApprox(hessian));
  config.information_min_sigma_rotation_rad = -1.0;
  EXPECT_THROW(LoopCloser(config, oracle), InvalidInput);
}

}  // namespace
}  // namespace legofn
