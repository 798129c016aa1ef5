#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "legofn/core/error.hpp"
#include "legofn/frontend/range_image.hpp"
#include "test_frontend_scene.hpp"

using namespace legofn;
using legofn::synth::deg;

namespace {

synth::Scene walled_scene() {
  synth::Scene scene;
  scene.ground_z = -1.7;
  // Four walls 15-25 m away so every beam of every sensor returns something.
  scene.boxes = {{{15, -30, -3}, {16, 30, 30}},
                 {{-26, -30, -3}, {-25, 30, 30}},
                 {{-30, 20, -3}, {30, 21, 30}},
                 {{-30, -19, -3}, {30, -18, 30}}};
  return scene;
}

std::vector<SensorModel> all_sensors() {
  return {synth::uniform_sensor(16, -15, 15, 1800), synth::uniform_sensor(32, -30.67, 10.67, 1800),
          synth::hdl64_sensor(), synth::uniform_sensor(128, -22.5, 22.5, 1024)};
}

}  // namespace

// Without a ring field every point must land on the beam that produced it, also for the
// non-uniform HDL-64 table and with calibration offsets of up to 0.08 deg per beam.
TEST(RangeImage, NearestBeamRecoversRingForAllPresets) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> offset(-deg(0.08), deg(0.08));
  for (const SensorModel& sensor : all_sensors()) {
    synth::SimOptions opt;
    opt.with_ring = true;
    for (int r = 0; r < sensor.rows(); ++r) opt.elevation_offsets_rad.push_back(offset(rng));
    Scan scan = synth::simulate(walled_scene(), sensor, opt);
    ASSERT_GT(scan.points.size(), 1000u);
    const std::vector<int> ring = scan.ring;
    scan.ring.clear();
    const RangeImage image = project_to_range_image(scan, sensor);
    EXPECT_EQ(image.num_dropped_invalid, 0) << sensor.name;
    int filled = 0, correct = 0;
    for (int px = 0; px < image.rows * image.cols; ++px) {
      if (image.empty(px)) continue;
      ++filled;
      correct += ring[static_cast<std::size_t>(image.point_index[static_cast<std::size_t>(px)])] ==
                 px / image.cols;
    }
    EXPECT_EQ(correct, filled) << sensor.name;
    EXPECT_EQ(filled, static_cast<int>(scan.points.size())) << sensor.name;  // no collisions
  }
}

TEST(RangeImage, UsesRingFieldAndColumnsFollowAzimuth) {
  const SensorModel sensor = synth::uniform_sensor(16, -15, 15, 360);
  Scan scan;
  // Azimuths half a bin (0.5 deg) past forward, left, behind and right.
  for (double az_deg : {0.5, 90.5, -179.5, -89.5})
    scan.points.push_back(10 * Vec3(std::cos(deg(az_deg)), std::sin(deg(az_deg)), 0));
  scan.ring = {3, 4, 5, 6};  // the ring field wins over the elevation
  const RangeImage image = project_to_range_image(scan, sensor);
  EXPECT_EQ(image.point_index[static_cast<std::size_t>(image.pixel(3, 180))], 0);
  EXPECT_EQ(image.point_index[static_cast<std::size_t>(image.pixel(4, 270))], 1);
  EXPECT_EQ(image.point_index[static_cast<std::size_t>(image.pixel(5, 0))], 2);
  EXPECT_EQ(image.point_index[static_cast<std::size_t>(image.pixel(6, 90))], 3);
  EXPECT_FLOAT_EQ(image.range_m[static_cast<std::size_t>(image.pixel(3, 180))], 10.0f);
}

TEST(RangeImage, DropsAndCountsInvalidPoints) {
  const SensorModel sensor = synth::uniform_sensor(16, -15, 15, 1800);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  Scan scan;
  scan.points = {{10, 0, 0},  {nan, 0, 0}, {inf, 1, 1}, {0.1, 0, 0},
                 {500, 0, 0}, {10, 0, 8},  {10, 1, 0}};  // NaN, inf, too close, too far, 38 deg up
  const RangeImage image = project_to_range_image(scan, sensor);
  EXPECT_EQ(image.num_dropped_invalid, 5);
  int filled = 0;
  for (int px = 0; px < image.rows * image.cols; ++px) filled += !image.empty(px);
  EXPECT_EQ(filled, 2);
}

TEST(RangeImage, CollisionKeepsCloserReturn) {
  const SensorModel sensor = synth::uniform_sensor(16, -15, 15, 1800);
  Scan scan;
  const Vec3 beam(std::cos(deg(1.1)), 0, -std::sin(deg(1.1)));  // nearest to row 7 (-1 deg)
  scan.points = {20 * beam, 10 * beam, 30 * beam};
  const RangeImage image = project_to_range_image(scan, sensor);
  const auto px = static_cast<std::size_t>(image.pixel(7, 900));
  EXPECT_EQ(image.point_index[px], 1);
  EXPECT_FLOAT_EQ(image.range_m[px], 10.0f);
}

TEST(RangeImage, RejectsBadInput) {
  SensorModel sensor = synth::uniform_sensor(16, -15, 15, 1800);
  Scan scan;
  scan.points = {{10, 0, 0}};
  scan.ring = {16};
  EXPECT_THROW(project_to_range_image(scan, sensor), InvalidInput);
  scan.ring = {1, 2};
  EXPECT_THROW(project_to_range_image(scan, sensor), InvalidInput);
  scan.ring.clear();
  scan.time = {0.f, 0.f};
  EXPECT_THROW(project_to_range_image(scan, sensor), InvalidInput);
  scan.time.clear();
  std::swap(sensor.vertical_angles_rad[0], sensor.vertical_angles_rad[1]);
  EXPECT_THROW(project_to_range_image(scan, sensor), InvalidInput);
  sensor.vertical_angles_rad = {0.0};
  EXPECT_THROW(project_to_range_image(scan, sensor), InvalidInput);
}
