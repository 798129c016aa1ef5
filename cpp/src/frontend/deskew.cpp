#include "legofn/frontend/deskew.hpp"

#include <limits>
#include <string>

#include "legofn/core/error.hpp"

namespace legofn {

Pose interpolate_motion(const Pose& T_start_end, double s) {
  const Eigen::AngleAxisd rotation(T_start_end.rotation());
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(s * rotation.angle(), rotation.axis()).toRotationMatrix();
  T.translation() = s * T_start_end.translation();
  return T;
}

PointCloud deskew(const PointCloud& points, const std::vector<float>& time_s,
                  const Pose& T_start_end, double scan_period_s) {
  if (time_s.size() != points.size())
    throw InvalidInput("deskew: " + std::to_string(time_s.size()) + " times for " +
                       std::to_string(points.size()) + " points");
  if (!(scan_period_s > 0.0)) throw InvalidInput("deskew: scan_period_s must be positive");
  // interpolate_motion per point, with the axis-angle decomposition (the costly part) done once
  // and the rotation re-used while the time stays the same (the points of one firing share it).
  const Eigen::AngleAxisd rotation(T_start_end.rotation());
  const Vec3& translation = T_start_end.translation();
  PointCloud out(points.size());
  const auto n = static_cast<std::ptrdiff_t>(points.size());
#pragma omp parallel if (n > 8192)
  {
    double last_s = std::numeric_limits<double>::quiet_NaN();
    Mat3 R = Mat3::Identity();
#pragma omp for schedule(dynamic, 4096)
    for (std::ptrdiff_t k = 0; k < n; ++k) {
      const auto i = static_cast<std::size_t>(k);
      const double s = time_s[i] / scan_period_s;
      if (!(s == last_s)) {
        R = Eigen::AngleAxisd(s * rotation.angle(), rotation.axis()).toRotationMatrix();
        last_s = s;
      }
      out[i] = R * points[i] + s * translation;
    }
  }
  return out;
}

}  // namespace legofn
