#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "legofn/frontend/frontend.hpp"
#include "test_frontend_scene.hpp"

using namespace legofn;

namespace {

constexpr double kHeight = 1.7;

ScanFeatures features_of(const synth::Scene& scene, const SensorModel& sensor,
                         const FrontEndConfig& config = {}) {
  synth::SimOptions opt;
  opt.T_world_lidar.translation().z() = kHeight;
  return FrontEnd(sensor, config).process(synth::simulate(scene, sensor, opt));
}

/// Horizontal distance from p (sensor frame) to the nearest vertical line through `lines`.
double to_vertical_lines(const Vec3& p, const std::vector<Eigen::Vector2d>& lines) {
  double best = 1e9;
  for (const auto& l : lines) best = std::min(best, (p.head<2>() - l).norm());
  return best;
}

}  // namespace

// A box face and a pole: edges on their vertical silhouettes, flats on the ground. (The face is
// seen at less than 30 deg incidence: beyond it the 60 deg clustering rule splits a surface.)
TEST(Features, EdgesOnObjectEdgesAndFlatsOnGround) {
  synth::Scene scene;
  scene.boxes = {{{8, -1, 0}, {10, 3, 2.5}}};
  scene.poles = {{-5, -3, 0.1, 0, 3}};
  const std::vector<Eigen::Vector2d> box_edges = {{8, -1}, {8, 3}};
  for (const SensorModel& sensor :
       {synth::uniform_sensor(16, -15, 15, 1800), synth::hdl64_sensor()}) {
    const ScanFeatures f = features_of(scene, sensor);
    ASSERT_GE(f.edge_sharp.size(), 10u) << sensor.name;
    ASSERT_GE(f.edge_less_sharp.size(), f.edge_sharp.size());
    for (const Vec3& p : f.edge_less_sharp) {
      const double d_box = to_vertical_lines(p, box_edges);
      const double d_pole = to_vertical_lines(p, {{-5, -3}});
      EXPECT_TRUE(d_box < 0.3 || d_pole < 0.15) << sensor.name << " edge at " << p.transpose();
      EXPECT_GT(p.z() + kHeight, 0.01);  // never on the ground
    }
    ASSERT_GE(f.planar_flat.size(), 50u);
    for (const Vec3& p : f.planar_flat) EXPECT_NEAR(p.z(), -kHeight, 1e-6);
    // Less-flat points cover the ground and the box faces, downsampled.
    const auto on_box = std::count_if(f.planar_less_flat.begin(), f.planar_less_flat.end(),
                                      [](const Vec3& p) { return p.z() + kHeight > 0.3; });
    EXPECT_GT(on_box, 20) << sensor.name;
    EXPECT_EQ(f.planar_less_flat.size(), f.planar_less_flat_row.size());
    EXPECT_EQ(f.edge_less_sharp.size(), f.edge_less_sharp_row.size());
    EXPECT_EQ(f.segmented.size(), f.segmented_label.size());
  }
}

// Behind a pole, the wall next to the pole's silhouette looks sharp in range but is occluded:
// no edge may be picked there unless the occlusion rule is switched off.
TEST(Features, OccludedPointsAreNotEdges) {
  synth::Scene scene;
  scene.boxes = {{{10, -20, 0}, {11, 20, 4}}};
  scene.poles = {{5, 0, 0.2, 0, 4}};
  const SensorModel sensor = synth::uniform_sensor(16, -15, 15, 1800);
  auto edges_on_wall_near_pole = [&](const FrontEndConfig& config) {
    const ScanFeatures f = features_of(scene, sensor, config);
    return std::count_if(f.edge_less_sharp.begin(), f.edge_less_sharp.end(),
                         [](const Vec3& p) { return p.x() > 9.5 && std::abs(p.y()) < 1.5; });
  };
  FrontEndConfig without;
  without.features.occlusion_jump_m = 1e9;
  EXPECT_GT(edges_on_wall_near_pole(without), 0);
  EXPECT_EQ(edges_on_wall_near_pole({}), 0);
}

// A wall seen at a grazing angle: its points differ strongly in range from both neighbours, so
// the parallel-beam rule rejects them. (A loose clustering angle keeps the grazing wall one
// cluster; at 60 deg it would split into column strips too small to keep.)
TEST(Features, ParallelBeamPointsAreNotEdges) {
  synth::Scene scene;
  scene.boxes = {{{-40, 2, 0}, {40, 2.5, 4}}};
  const SensorModel sensor = synth::hdl64_sensor();
  auto grazing_edges = [&](FrontEndConfig config) {
    config.clustering.angle_threshold_rad = synth::deg(2);
    const ScanFeatures f = features_of(scene, sensor, config);
    return std::count_if(f.edge_less_sharp.begin(), f.edge_less_sharp.end(), [](const Vec3& p) {
      return p.y() > 1.9 && std::abs(p.x()) > 15 && std::abs(p.x()) < 39;
    });
  };
  FrontEndConfig without;
  without.features.max_incidence_rad = 1.57;
  without.features.occlusion_jump_m = 1e9;
  EXPECT_GT(grazing_edges(without), 0);
  EXPECT_EQ(grazing_edges({}), 0);
}
