#include <gtest/gtest.h>

#include "legofn/core/error.hpp"
#include "legofn/frontend/frontend.hpp"
#include "legofn/odometry/odometry.hpp"
#include "test_frontend_scene.hpp"

using namespace legofn;
using synth::deg;

namespace {

ScanFeatures sweep(const synth::Scene& scene, const SensorModel& sensor,
                   const Pose& T_world_lidar) {
  synth::SimOptions opt;
  opt.T_world_lidar = T_world_lidar;
  return FrontEnd(sensor, {}).process(synth::simulate(scene, sensor, opt));
}

double rotation_error_rad(const Pose& a, const Pose& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

}  // namespace

// A known motion with all six components between two sweeps of an orchard block is recovered
// to 1 cm and 0.1 deg, starting from identity, for a 16- and a 64-beam sensor. (0.4 m per sweep
// is 4 m/s at 10 Hz. Trunk silhouettes move with the viewpoint, so scan-to-scan matching
// underestimates large steps by ~2 %: 1 m gives ~2 cm.)
TEST(Odometry, RecoversKnownMotion) {
  const synth::Scene scene = synth::orchard_scene();
  const Pose T_world_a = synth::make_pose(0, 0, 1.7, 0, 0, 0);
  const Pose T_a_b = synth::make_pose(0.4, 0.1, 0.03, deg(0.8), deg(-0.6), deg(3));
  for (const SensorModel& sensor :
       {synth::uniform_sensor(16, -15, 15, 1800), synth::hdl64_sensor()}) {
    Odometry odometry;
    const OdometryResult first = odometry.update(sweep(scene, sensor, T_world_a));
    EXPECT_TRUE(first.T_prev_curr.isApprox(Pose::Identity()));
    const OdometryResult r = odometry.update(sweep(scene, sensor, T_world_a * T_a_b));
    EXPECT_FALSE(r.degenerate) << sensor.name;
    EXPECT_LT((r.T_prev_curr.translation() - T_a_b.translation()).norm(), 0.01)
        << sensor.name << " t = " << r.T_prev_curr.translation().transpose();
    EXPECT_LT(rotation_error_rad(r.T_prev_curr, T_a_b), deg(0.1)) << sensor.name;
    EXPECT_GT(r.num_edge_correspondences, 20);
    EXPECT_GT(r.num_planar_correspondences, 50);
    EXPECT_TRUE(odometry.T_odom_lidar().isApprox(r.T_prev_curr));
  }
}

// Large steps (a fast platform, or a sequence taken at every 3rd-5th sweep): 1.5-2 m and 8-10 deg
// between two sweeps, from identity (no prior on the first step). Silhouettes of the trunks move
// with the viewpoint, which biases scan-to-scan matching short by ~1 % of the step here (measured
// 1.2-2.2 cm; the residuals at the true motion are biased along it, more iterations do not help);
// 2 % of the step plus 5 mm bounds it, and a lost axis or a stall in a local minimum (the initial
// offset is 2 m against trunks 4 m apart) lands far above. Rotation within 0.15 deg (measured
// 0.03-0.08 deg).
TEST(Odometry, RecoversLargeMotion) {
  const synth::Scene scene = synth::orchard_scene();
  const SensorModel sensor = synth::uniform_sensor(16, -15, 15, 1800);
  const Pose T_world_a = synth::make_pose(0, 0, 1.7, 0, 0, 0);
  for (const Pose& T_a_b : {synth::make_pose(1.5, 0.2, 0.05, deg(1), deg(-0.8), deg(8)),
                            synth::make_pose(2.0, -0.3, 0.05, deg(1), deg(-0.8), deg(-10))}) {
    Odometry odometry;
    odometry.update(sweep(scene, sensor, T_world_a));
    const OdometryResult r = odometry.update(sweep(scene, sensor, T_world_a * T_a_b));
    const double step_m = T_a_b.translation().norm();
    EXPECT_FALSE(r.degenerate);
    EXPECT_LT((r.T_prev_curr.translation() - T_a_b.translation()).norm(), 0.02 * step_m + 0.005)
        << "t = " << r.T_prev_curr.translation().transpose();
    EXPECT_LT(rotation_error_rad(r.T_prev_curr, T_a_b), deg(0.15));
  }
}

// Three sweeps at constant velocity: the second motion starts from the first (constant-velocity
// prior) and the accumulated pose is the product.
TEST(Odometry, AccumulatesMotion) {
  const synth::Scene scene = synth::orchard_scene();
  const SensorModel sensor = synth::uniform_sensor(16, -15, 15, 1800);
  const Pose step = synth::make_pose(0.5, -0.05, 0, 0, 0, deg(-2));
  Pose T_world = synth::make_pose(-2, 0, 1.7, 0, 0, 0);
  Odometry odometry;
  for (int i = 0; i < 3; ++i, T_world = T_world * step)
    odometry.update(sweep(scene, sensor, T_world));
  const Pose expected = step * step;
  EXPECT_LT((odometry.T_odom_lidar().translation() - expected.translation()).norm(), 0.02);
  EXPECT_LT(rotation_error_rad(odometry.T_odom_lidar(), expected), deg(0.2));
}

// An open field has no edges: (tx, ty, yaw) are unobservable. The odometry must say so and keep
// them at the prior instead of drifting, while the ground still fixes (tz, roll, pitch).
TEST(Odometry, FlagsDegenerateOpenField) {
  synth::Scene field;  // ground only
  const SensorModel sensor = synth::uniform_sensor(16, -15, 15, 1800);
  const Pose T_world_a = synth::make_pose(0, 0, 1.7, 0, 0, 0);
  const Pose T_a_b = synth::make_pose(0.5, 0.2, 0.05, deg(1), 0, deg(2));
  Odometry odometry;
  odometry.update(sweep(field, sensor, T_world_a));
  const OdometryResult r = odometry.update(sweep(field, sensor, T_world_a * T_a_b));
  EXPECT_TRUE(r.degenerate);
  EXPECT_TRUE(r.T_prev_curr.matrix().allFinite());
  EXPECT_LT(r.T_prev_curr.translation().head<2>().norm(), 1e-6);  // kept at the prior (identity)
  EXPECT_NEAR(r.T_prev_curr.translation().z(), T_a_b.translation().z(), 0.01);
  const Vec3 z_axis = r.T_prev_curr.linear().col(2), z_true = T_a_b.linear().col(2);
  EXPECT_LT(std::acos(std::min(1.0, z_axis.dot(z_true))), deg(0.1));  // roll and pitch
}

// A corridor of smooth walls: motion along it is unobservable.
TEST(Odometry, FlagsDegenerateCorridor) {
  synth::Scene corridor;
  corridor.boxes = {{{-200, 3, 0}, {200, 3.5, 4}}, {{-200, -3.5, 0}, {200, -3, 4}}};
  const SensorModel sensor = synth::uniform_sensor(16, -15, 15, 1800);
  const Pose T_world_a = synth::make_pose(0, 0, 1.7, 0, 0, 0);
  const Pose T_a_b = synth::make_pose(0.8, 0, 0, 0, 0, 0);
  Odometry odometry;
  odometry.update(sweep(corridor, sensor, T_world_a));
  const OdometryResult r = odometry.update(sweep(corridor, sensor, T_world_a * T_a_b));
  EXPECT_TRUE(r.degenerate);
  EXPECT_TRUE(r.T_prev_curr.matrix().allFinite());
  EXPECT_LT(r.T_prev_curr.translation().norm(), 0.8 + 0.05);  // no divergence
  EXPECT_LT(rotation_error_rad(r.T_prev_curr, T_a_b), deg(0.5));
}

TEST(Odometry, RejectsFeaturesWithoutRows) {
  ScanFeatures f;
  f.edge_less_sharp = {Vec3(1, 0, 0)};
  Odometry odometry;
  EXPECT_THROW(odometry.update(f), InvalidInput);
}

// A blind sweep (sensor covered, all returns too close) must not break the chain.
TEST(Odometry, EmptySweepIsDegenerateNotFatal) {
  const SensorModel sensor = synth::uniform_sensor(16, -15, 15, 1800);
  Odometry odometry;
  odometry.update(sweep(synth::orchard_scene(), sensor, synth::make_pose(0, 0, 1.7, 0, 0, 0)));
  Scan blind;
  blind.points.assign(100, Vec3(0.1, 0, 0));
  const ScanFeatures f = FrontEnd(sensor, {}).process(blind);
  EXPECT_EQ(f.num_dropped_invalid, 100);
  const OdometryResult r = odometry.update(f);
  EXPECT_TRUE(r.degenerate);
  EXPECT_TRUE(r.T_prev_curr.isApprox(Pose::Identity()));
}
