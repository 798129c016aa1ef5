#pragma once

#include "legofn/core/types.hpp"
#include "legofn/sim/raycast.hpp"

namespace legofn::sim {

/// Bilinear lookups and ray intersection on a HeightGrid (which it references, not copies).
class HeightField {
 public:
  explicit HeightField(const HeightGrid& grid);

  /// Height at (x, y); optionally the gradient.
  double height(double x, double y, double* dhdx = nullptr, double* dhdy = nullptr) const;

  /// Unit normal of the ground at (x, y).
  Vec3 normal(double x, double y) const;

  /// Range of the first crossing of the unit ray o + r d with the ground, +inf if none
  /// within max_range_m.
  double intersect(const Vec3& o, const Vec3& d, double max_range_m) const;

 private:
  double above(const Vec3& o, const Vec3& d, double r) const;

  const HeightGrid& g_;
  double min_m_ = 0.0;
  double max_m_ = 0.0;
  double max_slope_ = 0.0;  ///< steepest gradient between neighbouring nodes
};

}  // namespace legofn::sim
