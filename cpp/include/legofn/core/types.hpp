#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace legofn {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Pose = Eigen::Isometry3d;

/// A point cloud: positions only, in one frame named by the variable holding it.
using PointCloud = std::vector<Vec3>;

/// One LiDAR sweep as it arrives from the driver, in the sensor frame (x forward, y left, z up).
/// Optional fields are empty when the recording lacks them.
struct Scan {
  PointCloud points;             ///< m
  std::vector<float> intensity;  ///< same length as points, or empty
  std::vector<int> ring;         ///< laser index 0 = lowest beam, or empty
  std::vector<float> time;       ///< s since the start of the sweep, or empty
  double timestamp = 0.0;        ///< s, start of the sweep
};

}  // namespace legofn
