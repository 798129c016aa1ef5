// The heading side of the loop's agreement with odometry: a correction of the heading beyond
// odometry's drift is rejected, unless a turn odometry did not see (a heading-weak keyframe)
// explains it as a rotation of what followed about that turn.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "legofn/loop/closer.hpp"

namespace legofn {
namespace {

constexpr double kRadiusM = 20.0;

/// One keyframe per metre of a circle's arc (one per second), a lap and a bit: the true poses.
std::vector<Pose> circle(int count) {
  std::vector<Pose> truth(static_cast<size_t>(count), Pose::Identity());
  for (int i = 0; i < count; ++i) {
    const double a = i / kRadiusM;
    truth[i].linear() = Eigen::AngleAxisd(a + M_PI / 2, Vec3::UnitZ()).toRotationMatrix();
    truth[i].translation() = Vec3(kRadiusM * std::cos(a), kRadiusM * std::sin(a), 0.0);
  }
  return truth;
}

/// Keyframes whose estimates are exact up to keyframe `lost`, where odometry under-turned by
/// lost_rad: every later estimate is the truth rotated by -lost_rad about keyframe `lost`.
std::vector<Keyframe> lost_turn(const std::vector<Pose>& truth, int lost, double lost_rad) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  Pose about = Pose::Identity();
  about.linear() = Eigen::AngleAxisd(-lost_rad, Vec3::UnitZ()).toRotationMatrix();
  const Vec3 p = truth[static_cast<size_t>(lost)].translation();
  about.translation() = p - about.linear() * p;
  std::vector<Keyframe> kfs(truth.size());
  for (size_t i = 0; i < truth.size(); ++i) {
    kfs[i].scan_index = 10 * static_cast<int>(i);
    kfs[i].timestamp_s = static_cast<double>(i);
    kfs[i].T_world_lidar = static_cast<int>(i) >= lost ? about * truth[i] : truth[i];
    for (int k = 0; k < 100; ++k) kfs[i].loop_cloud.push_back(Vec3(u(rng), u(rng), u(rng)));
  }
  return kfs;
}

/// A registration that returns the true relative pose (times `error`) with a perfect score.
/// The guess is the estimates' relative pose, and the match's estimate is its true pose, so
/// truth = guess * T_world_query_estimate^-1 * T_world_query_true.
struct Oracle {
  const std::vector<Pose>& truth;
  const std::vector<Keyframe>& keyframes;
  int query = 0;
  Pose error = Pose::Identity();
  RegisterFn fn() {
    return [this](const PointCloud& src, const PointCloud&,
                  const registration::RegistrationOptions& o) {
      registration::RegistrationResult r;
      r.converged = true;
      r.T_target_source = o.T_target_source_guess *
                          keyframes[static_cast<size_t>(query)].T_world_lidar.inverse() *
                          truth[static_cast<size_t>(query)] * error;
      r.fitness = 0.01;
      r.num_inliers = src.size();
      return r;
    };
  }
};

LoopConfig judged_by_agreement() {
  LoopConfig config;
  config.min_overlap_ratio = 0.0;         // the clouds are noise: judged by agreement alone
  config.max_guess_correction_m = 100.0;  // the lost turn puts the guess metres off
  config.uniqueness_shift_m = 0.0;
  return config;
}

/// Runs queries first..last (one per keyframe) through one closer; the last attempt of each.
std::vector<LoopAttempt> close_each(LoopCloser& closer, Oracle& oracle,
                                    const std::vector<Keyframe>& kfs, int first, int last) {
  std::vector<LoopAttempt> out;
  for (int q = first; q <= last; ++q) {
    oracle.query = q;
    const auto attempts = closer.try_close(kfs, q);
    EXPECT_EQ(attempts.size(), 1u) << "query " << q;
    if (!attempts.empty()) out.push_back(attempts.back());
  }
  return out;
}

TEST(LoopHeading, ALostTurnExplainsTheHeadingCorrectionAWrongFitDoesNot) {
  const int lap = static_cast<int>(std::round(2 * M_PI * kRadiusM));
  const std::vector<Pose> truth = circle(lap + 3);
  const int lost = lap - 12;
  const double lost_rad = 0.2;  // 11 deg: beyond the heading allowance for ~130 m
  std::vector<Keyframe> kfs = lost_turn(truth, lost, lost_rad);
  const LoopConfig config = judged_by_agreement();
  Oracle oracle{truth, kfs};

  // No heading-weak keyframe: the true loops turn the heading by 11 deg, more than odometry
  // drifts (the drifted estimates are ~2.5 m off, within the position allowance).
  LoopCloser strict(config, oracle.fn());
  for (const LoopAttempt& a : close_each(strict, oracle, kfs, lap, lap + 2)) {
    EXPECT_FALSE(a.event.accepted);
    EXPECT_LT(a.event.match_scan, 100);
    EXPECT_NE(a.event.reason.find("heading correction"), std::string::npos) << a.event.reason;
  }

  // The turn at `lost` was weakly observed (another keyframe far from it too): the first loop
  // waits, the second makes the same correction and is accepted, the correction put at that
  // turn.
  kfs[static_cast<size_t>(lost)].heading_weak = true;
  kfs[20].heading_weak = true;
  LoopCloser closer(config, oracle.fn());
  const auto pivots = close_each(closer, oracle, kfs, lap, lap + 1);
  ASSERT_EQ(pivots.size(), 2u);
  EXPECT_FALSE(pivots[0].event.accepted);
  EXPECT_NE(pivots[0].event.reason.find("unconfirmed"), std::string::npos)
      << pivots[0].event.reason;
  ASSERT_TRUE(pivots[1].event.accepted) << pivots[1].event.reason;
  ASSERT_TRUE(pivots[1].constraint.has_value());
  EXPECT_EQ(pivots[1].constraint->heading_released, std::vector<int>{lost});

  // A long weak stretch through the turn: what is released is the turn's neighbourhood (within
  // heading_pivot_radius_m of the stretch's closest approach to the pivot), not all of it.
  for (int k = lost - 20; k <= lost + 8; ++k) kfs[static_cast<size_t>(k)].heading_weak = true;
  LoopCloser stretch(config, oracle.fn());
  const auto released = close_each(stretch, oracle, kfs, lap, lap + 1);
  ASSERT_TRUE(released.back().constraint.has_value()) << released.back().event.reason;
  const std::vector<int>& freed = released.back().constraint->heading_released;
  ASSERT_FALSE(freed.empty());
  EXPECT_LE(freed.front(), lost);
  EXPECT_GE(freed.back(), lost);
  EXPECT_LE(freed.size(), 11u);  // 1 m per keyframe: at most +-5 around the turn
  for (int k = lost - 20; k <= lost + 8; ++k) kfs[static_cast<size_t>(k)].heading_weak = k == lost;

  // A second loop that claims a different correction (1.5 m off) does not confirm the first.
  LoopCloser unconfirmed(config, oracle.fn());
  close_each(unconfirmed, oracle, kfs, lap, lap);
  oracle.error.translation() = Vec3(1.5, 0.0, 0.0);
  EXPECT_FALSE(close_each(unconfirmed, oracle, kfs, lap + 1, lap + 1).front().event.accepted);

  // Wrong fits, flipped by 180 deg as descriptor matches of opposite views are, agree with each
  // other, but their pivot is nowhere near the weak turn.
  oracle.error = Pose::Identity();
  oracle.error.linear() = Eigen::AngleAxisd(M_PI, Vec3::UnitZ()).toRotationMatrix();
  LoopCloser flips(config, oracle.fn());
  for (const LoopAttempt& a : close_each(flips, oracle, kfs, lap, lap + 2)) {
    EXPECT_FALSE(a.event.accepted);
    EXPECT_NE(a.event.reason.find("pivot"), std::string::npos) << a.event.reason;
  }

  // Pivots off: the weak turn is not considered.
  LoopConfig no_pivots = config;
  no_pivots.heading_pivot_radius_m = 0.0;
  oracle.error = Pose::Identity();
  LoopCloser off(no_pivots, oracle.fn());
  for (const LoopAttempt& a : close_each(off, oracle, kfs, lap, lap + 2))
    EXPECT_FALSE(a.event.accepted) << a.event.reason;
}

}  // namespace
}  // namespace legofn
