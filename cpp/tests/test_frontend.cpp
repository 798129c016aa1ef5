#include <gtest/gtest.h>

#include <limits>

#include "legofn/core/error.hpp"
#include "legofn/frontend/deskew.hpp"
#include "legofn/frontend/frontend.hpp"
#include "test_frontend_scene.hpp"

using namespace legofn;
using synth::deg;

namespace {

/// Four walls around the sensor and the ground: every point's true surface is known.
synth::Scene room() {
  synth::Scene scene;
  scene.boxes = {{{15, -30, 0}, {16, 30, 6}},
                 {{-26, -30, 0}, {-25, 30, 6}},
                 {{-30, 20, 0}, {30, 21, 6}},
                 {{-30, -19, 0}, {30, -18, 6}}};
  return scene;
}

/// Distance of a world point to the nearest room surface.
double surface_error(const Vec3& p) {
  const double d[] = {std::abs(p.x() - 15), std::abs(p.x() + 25), std::abs(p.y() - 20),
                      std::abs(p.y() + 18), std::abs(p.z())};
  return *std::min_element(std::begin(d), std::end(d));
}

double mean_surface_error(const PointCloud& cloud, const Pose& T_world_lidar) {
  double sum = 0;
  for (const Vec3& p : cloud) sum += surface_error(T_world_lidar * p);
  return sum / static_cast<double>(cloud.size());
}

}  // namespace

TEST(Deskew, InterpolationEndsAndComposes) {
  const Pose T = synth::make_pose(1.0, -0.2, 0.1, deg(2), deg(-1), deg(10));
  EXPECT_TRUE(interpolate_motion(T, 0.0).isApprox(Pose::Identity()));
  EXPECT_TRUE(interpolate_motion(T, 1.0).isApprox(T, 1e-12));
  const Pose half = interpolate_motion(T, 0.5);
  EXPECT_TRUE((half * half).linear().isApprox(T.linear(), 1e-12));
}

// A 16-beam sweep of room() during which the sensor moves 1.5 m and turns 8 deg.
struct MovingSweep {
  SensorModel sensor = synth::uniform_sensor(16, -15, 15, 1800);
  synth::SimOptions opt;
  Scan scan;
  MovingSweep() {
    opt.T_world_lidar = synth::make_pose(0, 0, 1.7, 0, 0, 0);
    opt.T_start_end = synth::make_pose(1.5, 0.3, 0, 0, 0, deg(8));
    opt.with_time = true;
    scan = synth::simulate(room(), sensor, opt);
  }
};

// A sensor moving 1.5 m and turning 8 deg during the sweep smears the walls by decimetres; the
// de-skewed sweep expressed at the sweep start lies on them again.
TEST(Deskew, FrontEndUndoesMotionDistortion) {
  const MovingSweep sweep;
  const auto& [sensor, opt, scan] = sweep;
  const FrontEnd with(sensor, {});
  FrontEndConfig off;
  off.deskew = false;
  const FrontEnd without(sensor, off);
  const double err_raw =
      mean_surface_error(without.process(scan, opt.T_start_end).segmented, opt.T_world_lidar);
  const double err_deskewed =
      mean_surface_error(with.process(scan, opt.T_start_end).segmented, opt.T_world_lidar);
  EXPECT_GT(err_raw, 0.2);
  EXPECT_LT(err_deskewed, 1e-3);
  // Without a time field there is nothing to de-skew with: the guess is ignored.
  Scan no_time = scan;
  no_time.time.clear();
  EXPECT_EQ(with.process(no_time, opt.T_start_end).segmented, without.process(scan).segmented);
}

// The pipeline segments a sweep once and places its features twice (raw for odometry,
// de-skewed for mapping): that must equal running the whole front end with each motion.
TEST(FrontEnd, OneSegmentationServesEveryDeskewing) {
  const MovingSweep sweep;
  const auto& [sensor, opt, scan] = sweep;
  const FrontEnd front_end(sensor, {});
  const SegmentedScan segmented = front_end.segment(scan);
  for (const Pose& motion : {Pose::Identity(), opt.T_start_end}) {
    const ScanFeatures once = front_end.extract(scan, segmented, motion);
    const ScanFeatures full = front_end.process(scan, motion);
    EXPECT_EQ(once.edge_less_sharp, full.edge_less_sharp);
    EXPECT_EQ(once.planar_less_flat, full.planar_less_flat);
    EXPECT_EQ(once.segmented, full.segmented);
    EXPECT_EQ(once.segmented_label, full.segmented_label);
    EXPECT_FALSE(once.edge_less_sharp.empty());
  }
  // The de-skewed placement moves the points, the raw one does not.
  EXPECT_NE(front_end.extract(scan, segmented, opt.T_start_end).segmented,
            front_end.extract(scan, segmented).segmented);
  SegmentedScan other = segmented;
  other.selection.rows.pop_back();
  EXPECT_THROW(front_end.extract(scan, other), InvalidInput);
}

TEST(Deskew, RejectsMismatchedTimes) {
  EXPECT_THROW(deskew({Vec3::Zero()}, {0.f, 0.1f}, Pose::Identity(), 0.1), InvalidInput);
  EXPECT_THROW(deskew({Vec3::Zero()}, {0.f}, Pose::Identity(), 0.0), InvalidInput);
}

TEST(FrontEnd, CountsInvalidPointsAndFillsEveryOutput) {
  const SensorModel sensor = synth::hdl64_sensor();
  synth::SimOptions opt;
  opt.T_world_lidar.translation().z() = 1.7;
  synth::Scene scene = synth::orchard_scene();
  Scan scan = synth::simulate(scene, sensor, opt);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < 7; ++i) scan.points.push_back(Vec3(nan, 0, 0));
  scan.points.push_back(Vec3(0.5, 0, 0));  // too close
  const ScanFeatures f = FrontEnd(sensor, {}).process(scan);
  EXPECT_EQ(f.num_dropped_invalid, 8);
  EXPECT_GE(f.num_clusters, 20);  // the trunks in range, the shed and the walls
  EXPECT_GT(f.ground.size(), 20000u);
  EXPECT_GT(f.edge_sharp.size(), 100u);
  EXPECT_GT(f.planar_flat.size(), 500u);
  for (int label : f.segmented_label) {
    EXPECT_GE(label, 0);
    EXPECT_LE(label, f.num_clusters);
  }
}

TEST(FrontEnd, RejectsUnusableSensor) {
  SensorModel sensor = synth::uniform_sensor(16, -15, 15, 1800);
  sensor.columns = 0;
  EXPECT_THROW(FrontEnd(sensor, {}), InvalidInput);
}
