#pragma once
// Synthetic scenes for the front-end and odometry tests: a ray-cast spinning LiDAR in a world of
// a ground plane, boxes and vertical poles, so every test knows the true answer.

#include <cmath>
#include <limits>
#include <vector>

#include "legofn/core/sensor.hpp"
#include "legofn/core/types.hpp"
#include "legofn/frontend/deskew.hpp"

namespace legofn::synth {

inline double deg(double d) { return d * M_PI / 180.0; }

struct Box {
  Vec3 min, max;
};
struct Pole {
  double x, y, radius, z_min, z_max;
};

struct Scene {
  bool has_ground = true;
  double ground_z = 0.0;
  std::vector<Box> boxes;
  std::vector<Pole> poles;

  /// Distance along the unit ray to the first surface, +inf when nothing is hit.
  double cast(const Vec3& o, const Vec3& d) const {
    double best = std::numeric_limits<double>::infinity();
    if (has_ground && d.z() < -1e-9) {
      const double t = (ground_z - o.z()) / d.z();
      if (t > 0) best = t;
    }
    for (const Box& b : boxes) {
      double t0 = 0.0, t1 = best;
      bool hit = true;
      for (int a = 0; a < 3 && hit; ++a) {
        if (std::abs(d[a]) < 1e-12) {
          hit = o[a] >= b.min[a] && o[a] <= b.max[a];
          continue;
        }
        double ta = (b.min[a] - o[a]) / d[a], tb = (b.max[a] - o[a]) / d[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
        hit = t0 <= t1;
      }
      if (hit && t0 > 1e-6) best = t0;
    }
    for (const Pole& p : poles) {
      const double dx = o.x() - p.x, dy = o.y() - p.y;
      const double a = d.x() * d.x() + d.y() * d.y(), b = 2 * (dx * d.x() + dy * d.y());
      const double c = dx * dx + dy * dy - p.radius * p.radius, disc = b * b - 4 * a * c;
      if (a < 1e-12 || disc < 0) continue;
      const double t = (-b - std::sqrt(disc)) / (2 * a);
      const double z = o.z() + t * d.z();
      if (t > 1e-6 && t < best && z >= p.z_min && z <= p.z_max) best = t;
    }
    return best;
  }
};

inline SensorModel uniform_sensor(int rows, double min_deg, double max_deg, int cols) {
  SensorModel s;
  s.name = "test" + std::to_string(rows);
  for (int r = 0; r < rows; ++r)
    s.vertical_angles_rad.push_back(deg(min_deg + (max_deg - min_deg) * r / (rows - 1)));
  s.columns = cols;
  s.min_range_m = 0.5;
  s.max_range_m = 120.0;
  return s;
}

/// HDL-64E as in KITTI: 32 lower beams 0.5 deg apart, 32 upper beams 1/3 deg apart.
inline SensorModel hdl64_sensor() {
  SensorModel s;
  s.name = "hdl64";
  for (int r = 0; r < 32; ++r) s.vertical_angles_rad.push_back(deg(-24.33 + 0.5 * r));
  for (int r = 0; r < 32; ++r) s.vertical_angles_rad.push_back(deg(-8.33 + r / 3.0));
  s.columns = 2048;
  s.min_range_m = 2.5;
  s.max_range_m = 120.0;
  return s;
}

struct SimOptions {
  Pose T_world_lidar = Pose::Identity();  ///< sensor pose at the sweep start
  Pose T_start_end = Pose::Identity();    ///< motion during the sweep (constant velocity)
  bool with_time = false;
  bool with_ring = false;
  std::vector<double> elevation_offsets_rad;  ///< per beam, to mimic calibration offsets
};

/// One sweep, columns fired in order over the scan period; points in the sensor frame at the
/// time each was measured (so a moving sensor yields a distorted sweep).
inline Scan simulate(const Scene& scene, const SensorModel& sensor, const SimOptions& opt = {}) {
  Scan scan;
  for (int c = 0; c < sensor.columns; ++c) {
    const double s = (c + 0.5) / sensor.columns;
    const Pose T_world_t = opt.T_world_lidar * interpolate_motion(opt.T_start_end, s);
    const double az = -M_PI + 2.0 * M_PI * s;
    for (int r = 0; r < sensor.rows(); ++r) {
      double el = sensor.vertical_angles_rad[static_cast<std::size_t>(r)];
      if (!opt.elevation_offsets_rad.empty())
        el += opt.elevation_offsets_rad[static_cast<std::size_t>(r)];
      const Vec3 d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      const double t = scene.cast(T_world_t.translation(), T_world_t.linear() * d);
      if (!(t <= sensor.max_range_m) || t < sensor.min_range_m) continue;
      scan.points.push_back(t * d);
      if (opt.with_ring) scan.ring.push_back(r);
      if (opt.with_time) scan.time.push_back(static_cast<float>(s * sensor.scan_period_s));
    }
  }
  return scan;
}

}  // namespace legofn::synth

namespace legofn::synth {

/// An orchard block: two rows of trunks 3 m either side of the sensor, a shed and a wall, on flat
/// ground. Enough structure for every direction of the odometry.
inline Scene orchard_scene() {
  Scene scene;
  for (int i = -6; i <= 6; ++i) {
    scene.poles.push_back({4.0 * i + 0.5, 3.0, 0.15, 0.0, 3.0});
    scene.poles.push_back({4.0 * i - 0.5, -3.5, 0.12, 0.0, 3.0});
  }
  scene.boxes.push_back({{10, 6, 0}, {14, 10, 3}});        // shed
  scene.boxes.push_back({{-12, -12, 0}, {-4, -11, 2.5}});  // wall
  scene.boxes.push_back({{22, -4, 0}, {23, 5, 2.5}});      // end wall of the block
  return scene;
}

inline Pose make_pose(double x, double y, double z, double roll, double pitch, double yaw) {
  Pose T = Pose::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
                Eigen::AngleAxisd(roll, Vec3::UnitX()))
                   .toRotationMatrix();
  T.translation() = Vec3(x, y, z);
  return T;
}

}  // namespace legofn::synth
