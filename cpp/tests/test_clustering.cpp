#include <gtest/gtest.h>

#include <map>
#include <set>

#include "legofn/core/error.hpp"
#include "legofn/frontend/clustering.hpp"
#include "legofn/frontend/ground_segmentation.hpp"
#include "test_frontend_scene.hpp"

using namespace legofn;

namespace {

struct Segmented {
  Scan scan;
  RangeImage image;
  std::vector<int> labels;
  int clusters = 0;
};

Segmented segment(const synth::Scene& scene, const SensorModel& sensor,
                  const ClusteringConfig& config) {
  synth::SimOptions opt;
  opt.T_world_lidar.translation().z() = 1.7;
  Segmented s;
  s.scan = synth::simulate(scene, sensor, opt);
  s.image = project_to_range_image(s.scan, sensor);
  s.labels = segment_ground(s.image, s.scan.points, sensor, {});
  s.clusters = cluster_range_image(s.image, sensor, config, s.labels);
  return s;
}

/// Labels of the returns inside an axis-aligned world region (sensor at z = 1.7).
std::multiset<int> labels_in(const Segmented& s, const synth::Box& region) {
  std::multiset<int> out;
  for (std::size_t px = 0; px < s.labels.size(); ++px) {
    if (s.image.empty(static_cast<int>(px))) continue;
    const Vec3 p =
        s.scan.points[static_cast<std::size_t>(s.image.point_index[px])] + Vec3(0, 0, 1.7);
    if ((p.array() >= region.min.array()).all() && (p.array() <= region.max.array()).all())
      out.insert(s.labels[px]);
  }
  return out;
}

/// The region of an object minus its lowest 0.5 m: LeGO-LOAM's slope rule labels the foot of an
/// object ground when the beam below it hit the ground just in front.
synth::Box above_ground(const synth::Box& b) {
  return {b.min + Vec3(-0.01, -0.01, 0.5), b.max + Vec3(0.01, 0.01, 0.01)};
}

}  // namespace

// Boxes taller than the sensor (no visible horizontal top, which LeGO-LOAM's rule would call
// ground) facing it (grazing faces split into column strips under the 60 deg criterion).
TEST(Clustering, TwoBoxesAreTwoClustersAndTinyObjectIsDropped) {
  synth::Scene scene;
  const synth::Box a{{6, -1, 0}, {8, 1, 2.5}}, b{{-1, 6, 0}, {1, 8, 2.5}};
  scene.boxes = {a, b};
  const synth::Box tiny{{-0.1, -8.1, 0}, {0.1, -7.9, 1.0}};
  // A stake, thin enough that each sensor sees it with a handful of returns.
  const std::vector<std::pair<SensorModel, synth::Pole>> cases = {
      {synth::uniform_sensor(16, -15, 15, 1800), {0, -8, 0.04, 0, 1.0}},
      {synth::hdl64_sensor(), {0, -8, 0.02, 0, 0.8}}};
  for (const auto& [sensor, stake] : cases) {
    scene.poles = {stake};
    const Segmented s = segment(scene, sensor, {});
    EXPECT_EQ(s.clusters, 2) << sensor.name;
    const auto in_a = labels_in(s, above_ground(a)), in_b = labels_in(s, above_ground(b));
    const auto in_tiny = labels_in(s, above_ground(tiny));
    ASSERT_GE(in_a.size(), 30u);
    ASSERT_GE(in_b.size(), 30u);
    ASSERT_GE(in_tiny.size(), 1u) << sensor.name;
    ASSERT_LT(in_tiny.size(), 30u);
    EXPECT_EQ(std::set<int>(in_a.begin(), in_a.end()).size(), 1u);  // one id for the whole box
    EXPECT_EQ(std::set<int>(in_b.begin(), in_b.end()).size(), 1u);
    EXPECT_GT(*in_a.begin(), 0);
    EXPECT_GT(*in_b.begin(), 0);
    EXPECT_NE(*in_a.begin(), *in_b.begin());
    for (int l : in_tiny) EXPECT_EQ(l, static_cast<int>(Label::kOutlier));
  }
}

// A thin far pole has fewer than 30 returns but spans many rows: kept only with the exception.
TEST(Clustering, VerticalSpanExceptionKeepsThinPoles) {
  synth::Scene scene;
  scene.poles = {{25, 0, 0.05, 0, 6}};
  const SensorModel sensor = synth::uniform_sensor(16, -15, 15, 1800);
  const synth::Box region{{24.8, -0.2, 0.5}, {25.2, 0.2, 6}};
  ClusteringConfig config;
  const Segmented plain = segment(scene, sensor, config);
  const auto returns = labels_in(plain, region);
  ASSERT_GE(returns.size(), 5u);
  ASSERT_LT(returns.size(), 30u);
  EXPECT_EQ(plain.clusters, 0);
  config.vertical_span_exception = true;
  const Segmented with_exception = segment(scene, sensor, config);
  EXPECT_EQ(with_exception.clusters, 1);
  for (int l : labels_in(with_exception, region)) EXPECT_EQ(l, 1);
}

TEST(Clustering, RejectsMismatchedLabels) {
  const SensorModel sensor = synth::uniform_sensor(16, -15, 15, 1800);
  Scan scan;
  scan.points = {{10, 0, 0}};
  const RangeImage image = project_to_range_image(scan, sensor);
  std::vector<int> labels(3, 0);
  EXPECT_THROW(cluster_range_image(image, sensor, {}, labels), InvalidInput);
}
