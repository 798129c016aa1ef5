#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "legofn/mapping/mapping.hpp"

namespace legofn {
namespace {

struct Scene {
  PointCloud edge_world, surf_world;
};

void add_plane(PointCloud& cloud, const Vec3& origin, const Vec3& u, const Vec3& v, double lu,
               double lv, double step) {
  for (double a = 0.0; a <= lu; a += step)
    for (double b = 0.0; b <= lv; b += step) cloud.push_back(origin + a * u + b * v);
}

/// Ground, walls and poles. with_cross_structure = false leaves only a corridor along x
/// (ground and two walls), where x is unobservable.
Scene make_scene(bool with_cross_structure) {
  Scene s;
  add_plane(s.surf_world, {-20, -8, -1}, Vec3::UnitX(), Vec3::UnitY(), 40, 16, 0.3);
  add_plane(s.surf_world, {-20, 8, -1}, Vec3::UnitX(), Vec3::UnitZ(), 40, 4, 0.3);
  add_plane(s.surf_world, {-20, -8, -1}, Vec3::UnitX(), Vec3::UnitZ(), 40, 4, 0.3);
  if (with_cross_structure) {
    add_plane(s.surf_world, {12, -8, -1}, Vec3::UnitY(), Vec3::UnitZ(), 16, 4, 0.3);
    for (const Vec3& base : {Vec3(4, 3, -1), Vec3(-5, -4, -1), Vec3(7, -5, -1), Vec3(-2, 5, -1)})
      for (double z = 0.0; z <= 4.0; z += 0.05) s.edge_world.push_back(base + Vec3(0, 0, z));
  }
  return s;
}

PointCloud observe(const PointCloud& world, const Pose& T_world_lidar, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, 0.01);
  PointCloud lidar;
  const Pose T_lidar_world = T_world_lidar.inverse();
  for (size_t i = 0; i < world.size(); i += 2)
    lidar.push_back(T_lidar_world * world[i] + Vec3(noise(rng), noise(rng), noise(rng)));
  return lidar;
}

Pose true_offset() {
  Pose T = Pose::Identity();
  T.linear() = (Eigen::AngleAxisd(0.05, Vec3::UnitZ()) * Eigen::AngleAxisd(0.01, Vec3::UnitX()))
                   .toRotationMatrix();
  T.translation() = Vec3(0.3, -0.2, 0.05);
  return T;
}

TEST(Mapping, RecoversKnownOffsetAgainstSubMap) {
  std::mt19937 rng(1);
  const Scene scene = make_scene(true);
  const SubMap submap(scene.edge_world, scene.surf_world);
  const Pose T_true = true_offset();
  const MappingResult r = match_scan_to_map(observe(scene.edge_world, T_true, rng),
                                            observe(scene.surf_world, T_true, rng), submap,
                                            Pose::Identity(), MappingConfig{});
  ASSERT_TRUE(r.matched);
  EXPECT_FALSE(r.degenerate);
  EXPECT_GT(r.num_edge_matches, 50);
  EXPECT_LT((r.T_world_lidar.translation() - T_true.translation()).norm(), 0.01);
  EXPECT_LT(Eigen::AngleAxisd(r.T_world_lidar.rotation().transpose() * T_true.rotation()).angle(),
            1e-3);
}

// Re-using correspondences near convergence must land where re-searching every step lands,
// with fewer searches' worth of work but the same answer.
TEST(Mapping, ReusedCorrespondencesConvergeLikeReSearching) {
  std::mt19937 rng(3);
  const Scene scene = make_scene(true);
  const SubMap submap(scene.edge_world, scene.surf_world);
  const Pose T_true = true_offset();
  const PointCloud edge = observe(scene.edge_world, T_true, rng);
  const PointCloud surf = observe(scene.surf_world, T_true, rng);
  MappingConfig every_step;
  every_step.reuse_translation_m = 0.0;
  every_step.reuse_rotation_rad = 0.0;
  const MappingResult searched =
      match_scan_to_map(edge, surf, submap, Pose::Identity(), every_step);
  const MappingResult reused =
      match_scan_to_map(edge, surf, submap, Pose::Identity(), MappingConfig{});
  ASSERT_TRUE(searched.matched && reused.matched);
  EXPECT_LT((reused.T_world_lidar.translation() - T_true.translation()).norm(), 0.01);
  EXPECT_LT((reused.T_world_lidar.translation() - searched.T_world_lidar.translation()).norm(),
            2e-3);
  EXPECT_LT(Eigen::AngleAxisd(reused.T_world_lidar.rotation().transpose() *
                              searched.T_world_lidar.rotation())
                .angle(),
            2e-4);
}

// Scan-to-map matching must not depend on where the world origin is: the same scan against the
// same map, both moved rigidly far from the origin (as after a long run), gives the same normal
// equations up to a rotation. With a perturbation about the world origin the sensor's yaw became
// almost a translation there, got a small eigenvalue and was frozen by the degeneracy test.
TEST(Mapping, FarFromWorldOriginMatchesLikeAtIt) {
  const Scene scene = make_scene(true);
  const Pose T_true = true_offset();
  Pose T_far_world = Pose::Identity();  // 360 m out, turned by 2.5 rad
  T_far_world.linear() = Eigen::AngleAxisd(2.5, Vec3::UnitZ()).toRotationMatrix();
  T_far_world.translation() = Vec3(300.0, -200.0, 3.0);
  std::mt19937 rng_near(4), rng_far(4);  // same noise: the same scan in the lidar frame
  const MappingResult near = match_scan_to_map(
      observe(scene.edge_world, T_true, rng_near), observe(scene.surf_world, T_true, rng_near),
      SubMap(scene.edge_world, scene.surf_world), Pose::Identity(), MappingConfig{});
  PointCloud edge_far, surf_far;
  for (const Vec3& p : scene.edge_world) edge_far.push_back(T_far_world * p);
  for (const Vec3& p : scene.surf_world) surf_far.push_back(T_far_world * p);
  const MappingResult far = match_scan_to_map(
      observe(scene.edge_world, T_true, rng_far), observe(scene.surf_world, T_true, rng_far),
      SubMap(edge_far, surf_far), T_far_world, MappingConfig{});
  ASSERT_TRUE(near.matched && far.matched);
  EXPECT_FALSE(far.degenerate);
  // Within 5%: rounding breaks ties between equidistant grid neighbours differently, which
  // changes a few matches. Rotating about the world origin made the smallest ~1e4 times smaller.
  for (int i = 0; i < 6; ++i)
    EXPECT_NEAR(far.eigenvalues(i), near.eigenvalues(i), 0.05 * near.eigenvalues(i)) << i;
  const Pose error = (T_far_world * T_true).inverse() * far.T_world_lidar;
  EXPECT_LT(error.translation().norm(), 0.01);
  EXPECT_LT(Eigen::AngleAxisd(error.rotation()).angle(), 1e-3);
}

TEST(Mapping, CorridorIsDegenerateAndKeepsGuessAlongIt) {
  std::mt19937 rng(2);
  const Scene scene = make_scene(false);
  const SubMap submap(scene.edge_world, scene.surf_world);
  Pose T_true = Pose::Identity();
  T_true.translation() = Vec3(0.0, 0.15, 0.05);
  Pose guess = Pose::Identity();
  guess.translation() = Vec3(0.4, 0.0, 0.0);  // 0.4 m off along the unobservable axis
  const MappingResult r =
      match_scan_to_map({}, observe(scene.surf_world, T_true, rng), submap, guess, MappingConfig{});
  ASSERT_TRUE(r.matched);
  EXPECT_TRUE(r.degenerate);
  EXPECT_NEAR(r.T_world_lidar.translation().x(), 0.4, 0.02);   // frozen, no divergence
  EXPECT_NEAR(r.T_world_lidar.translation().y(), 0.15, 0.01);  // observable axes still solved
  EXPECT_NEAR(r.T_world_lidar.translation().z(), 0.05, 0.01);
}

// Given a constant-velocity prediction, the frozen axis takes it instead of the guess (odometry's
// estimate, noise along an axis the scan cannot observe), and the observable axes are still
// solved. The prediction is 0.3 m from the guess along x only.
TEST(Mapping, CorridorKeepsThePredictionAlongIt) {
  std::mt19937 rng(2);
  const Scene scene = make_scene(false);
  const SubMap submap(scene.edge_world, scene.surf_world);
  Pose T_true = Pose::Identity();
  T_true.translation() = Vec3(0.0, 0.15, 0.05);
  Pose guess = Pose::Identity(), predicted = Pose::Identity();
  guess.translation() = Vec3(0.4, 0.0, 0.0);
  predicted.translation() = Vec3(0.1, 0.1, 0.0);
  const MappingResult r = match_scan_to_map({}, observe(scene.surf_world, T_true, rng), submap,
                                            guess, MappingConfig{}, predicted);
  ASSERT_TRUE(r.matched);
  EXPECT_TRUE(r.degenerate);
  EXPECT_NEAR(r.T_world_lidar.translation().x(), 0.1, 0.02);   // the prediction, not 0.4
  EXPECT_NEAR(r.T_world_lidar.translation().y(), 0.15, 0.01);  // observed: the truth
  EXPECT_NEAR(r.T_world_lidar.translation().z(), 0.05, 0.01);
}

// Bare bumpy ground (the farm's open road): only (z, roll, pitch) are observed. Unit-free, the
// heading is weak like (x, y) and takes the prediction; raw, its eigenvalue was r^2 times the
// bumps' tiny horizontal normals (800-8000 on the farm) and odometry's spurious yaw was kept.
TEST(Mapping, BareGroundLeavesTheHeadingToThePrediction) {
  std::mt19937 rng(3);
  PointCloud ground;
  for (double x = -20.0; x <= 20.0; x += 0.3)
    for (double y = -20.0; y <= 20.0; y += 0.3)
      if (x * x + y * y < 400.0)
        ground.push_back(Vec3(x, y, -1.0 + 0.04 * std::sin(x / 1.3) * std::cos(y / 1.7)));
  const SubMap submap(PointCloud{}, ground);
  Pose guess = Pose::Identity();
  guess.linear() = Eigen::AngleAxisd(0.05, Vec3::UnitZ()).toRotationMatrix();
  const MappingResult r = match_scan_to_map({}, observe(ground, Pose::Identity(), rng), submap,
                                            guess, MappingConfig{}, Pose::Identity());
  ASSERT_TRUE(r.matched);
  const MappingConfig config;
  EXPECT_LT(r.eigenvalues(2), config.prior_eigenvalue);  // x, y and yaw: weak
  EXPECT_GT(r.eigenvalues(3), config.prior_eigenvalue);  // z, roll, pitch: observed
  const double yaw = std::atan2(r.T_world_lidar(1, 0), r.T_world_lidar(0, 0));
  EXPECT_LT(std::abs(yaw), 0.01);  // back to the prediction from odometry's 0.05 rad
}

TEST(Mapping, TooFewMatchesKeepsTheGuess) {
  const Scene scene = make_scene(true);
  const SubMap submap(scene.edge_world, scene.surf_world);
  Pose guess = Pose::Identity();
  guess.translation() = Vec3(100, 0, 0);  // nothing of the map near the scan
  const PointCloud few{Vec3(1, 0, 0), Vec3(0, 1, 0)};
  const MappingResult r = match_scan_to_map(few, few, submap, guess, MappingConfig{});
  EXPECT_FALSE(r.matched);
  EXPECT_TRUE(r.T_world_lidar.isApprox(guess));
}

TEST(Keyframes, SelectionByDistanceAndAngle) {
  KeyframeConfig config;
  Pose T = Pose::Identity();
  T.translation() = Vec3(0.5 * config.distance_m, 0, 0);
  EXPECT_FALSE(is_new_keyframe(T, config));
  T.translation() = Vec3(1.01 * config.distance_m, 0, 0);
  EXPECT_TRUE(is_new_keyframe(T, config));
  Pose R = Pose::Identity();
  R.linear() = Eigen::AngleAxisd(1.1 * config.angle_rad, Vec3::UnitZ()).toRotationMatrix();
  EXPECT_TRUE(is_new_keyframe(R, config));
}

TEST(Keyframes, SubMapIsBoundedToLatestKeyframes) {
  MappingConfig config;
  config.submap_keyframes = 3;
  std::vector<Keyframe> keyframes(10);
  for (int i = 0; i < 10; ++i) {
    keyframes[i].T_world_lidar.translation() = Vec3(10.0 * i, 0, 0);
    keyframes[i].surf = {Vec3(0, 0, 0), Vec3(1, 0, 0)};
  }
  const auto submap = SubMap::from_keyframes(keyframes, config);
  ASSERT_EQ(submap->surf().size(), 6u);
  for (const Vec3& p : submap->surf()) EXPECT_GE(p.x(), 70.0);  // keyframes 7, 8, 9 only
}

}  // namespace
}  // namespace legofn
