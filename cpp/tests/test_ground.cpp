#include <gtest/gtest.h>

#include "legofn/frontend/ground_segmentation.hpp"
#include "test_frontend_scene.hpp"

using namespace legofn;
using legofn::synth::deg;

namespace {

struct Labelled {
  Scan scan;
  RangeImage image;
  std::vector<int> labels;
};

Labelled label(const synth::Scene& scene, const SensorModel& sensor, const Pose& T_world_lidar) {
  synth::SimOptions opt;
  opt.T_world_lidar = T_world_lidar;
  Labelled out;
  out.scan = synth::simulate(scene, sensor, opt);
  out.image = project_to_range_image(out.scan, sensor);
  out.labels = segment_ground(out.image, out.scan.points, sensor, {});
  return out;
}

Pose at_height(double z) {
  Pose T = Pose::Identity();
  T.translation().z() = z;
  return T;
}

}  // namespace

TEST(Ground, FlatPlaneIsAllGround) {
  synth::Scene scene;  // ground only, z = 0
  for (const SensorModel& sensor :
       {synth::uniform_sensor(16, -15, 15, 1800), synth::hdl64_sensor()}) {
    const Labelled l = label(scene, sensor, at_height(1.7));
    int filled = 0, ground = 0;
    for (std::size_t px = 0; px < l.labels.size(); ++px) {
      filled += !l.image.empty(static_cast<int>(px));
      ground += l.labels[px] == static_cast<int>(Label::kGround);
    }
    EXPECT_GT(filled, 10000) << sensor.name;
    EXPECT_EQ(ground, filled) << sensor.name;
  }
}

TEST(Ground, ObjectsAreNotGroundAndGentleSlopeIs) {
  synth::Scene scene;
  scene.boxes = {{{5, -1, 0}, {7, 1, 2}}};
  scene.poles = {{-4, 3, 0.2, 0, 4}};
  // Tilt the sensor by 4 deg: the ground is a gentle slope in its frame. Beyond 15 m the ground is
  // seen by beams above the horizon, which are never ground candidates.
  Pose T = at_height(1.7);
  T.linear() = Eigen::AngleAxisd(deg(4), Vec3::UnitX()).toRotationMatrix();
  const SensorModel sensor = synth::uniform_sensor(16, -15, 15, 1800);
  const Labelled l = label(scene, sensor, T);
  int object = 0, object_ground = 0, floor = 0, floor_ground = 0;
  for (std::size_t px = 0; px < l.labels.size(); ++px) {
    if (l.image.empty(static_cast<int>(px))) continue;
    const Vec3 p = T * l.scan.points[static_cast<std::size_t>(l.image.point_index[px])];
    const bool is_ground = l.labels[px] == static_cast<int>(Label::kGround);
    if (p.z() > 0.3) {  // an object's foot may be ground (LeGO-LOAM's slope rule)
      ++object;
      object_ground += is_ground;
    } else if (p.z() < 0.05 && p.head<2>().norm() < 15 &&
               (p.head<2>() - Eigen::Vector2d(6, 0)).norm() > 3 &&
               (p.head<2>() - Eigen::Vector2d(-4, 3)).norm() > 2) {
      ++floor;
      floor_ground += is_ground;
    }
  }
  EXPECT_GT(object, 200);
  EXPECT_EQ(object_ground, 0);
  EXPECT_GT(floor, 5000);
  EXPECT_GE(floor_ground, 0.99 * floor);
}

// Pitching the sensor by 25 deg makes the ground ahead a 25 deg slope in its frame.
TEST(Ground, SteepSlopeIsNotGround) {
  synth::Scene scene;
  Pose T = at_height(1.7);
  T.linear() = Eigen::AngleAxisd(deg(25), Vec3::UnitY()).toRotationMatrix();
  const SensorModel sensor = synth::uniform_sensor(16, -15, 15, 1800);
  const Labelled l = label(scene, sensor, T);
  int ahead = 0, ahead_ground = 0;
  for (std::size_t px = 0; px < l.labels.size(); ++px) {
    if (l.image.empty(static_cast<int>(px))) continue;
    const Vec3& p = l.scan.points[static_cast<std::size_t>(l.image.point_index[px])];
    if (std::abs(std::atan2(p.y(), p.x())) > deg(30)) continue;
    ++ahead;
    ahead_ground += l.labels[px] == static_cast<int>(Label::kGround);
  }
  EXPECT_GT(ahead, 1000);
  EXPECT_EQ(ahead_ground, 0);
}
