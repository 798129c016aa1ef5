#pragma once

#include <vector>

#include "legofn/core/types.hpp"

namespace legofn {

/// The pose reached after the fraction s of a constant-velocity motion T_start_end (s in [0, 1]
/// and beyond): rotation by s times its angle about its axis, translation scaled by s.
Pose interpolate_motion(const Pose& T_start_end, double s);

/// Removes the motion distortion of a sweep: a point measured at time t (s since the sweep start)
/// is expressed in the sensor frame at the sweep start, p_start = T_start_t p, assuming the sensor
/// moves with constant velocity by T_start_end over scan_period_s. Throws InvalidInput when the
/// sizes differ or the period is not positive.
PointCloud deskew(const PointCloud& points, const std::vector<float>& time_s,
                  const Pose& T_start_end, double scan_period_s);

}  // namespace legofn
