#pragma once

#include "legofn/core/types.hpp"

namespace legofn {

/// The cross-product matrix: skew(v) * u = v x u. The SO(3) generator of every Jacobian here
/// (d(R p)/dw = -skew(R p) for R <- exp(w) R).
inline Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

}  // namespace legofn
