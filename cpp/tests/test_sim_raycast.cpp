#include <gtest/gtest.h>

#include <cmath>

#include "legofn/core/error.hpp"
#include "legofn/sim/height_field.hpp"
#include "legofn/sim/raycast.hpp"

namespace legofn::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

Sweep levelSweep(int rows, int cols, const Vec3& origin) {
  Sweep s;
  s.elevation_rad = Eigen::VectorXd::LinSpaced(rows, -15 * kPi / 180, 15 * kPi / 180);
  s.azimuth_rad.resize(cols);
  for (int c = 0; c < cols; ++c) s.azimuth_rad(c) = kPi - 2 * kPi * (c + 0.5) / cols;
  s.origins = origin.transpose().replicate(cols, 1);
  s.rotations.resize(cols, 9);
  for (int c = 0; c < cols; ++c) s.rotations.row(c) << 1, 0, 0, 0, 1, 0, 0, 0, 1;
  s.max_range_m = 100;
  return s;
}

HeightGrid flatGround() { return {RowMatX::Zero(40, 40), -10.0, -10.0, 0.5}; }

TEST(SimRaycast, BeamHitsKnownCylinderAtAnalyticRange) {
  PrimitiveSet cyl{Shape::kCylinder, RowMat3(1, 3), RowMat3(1, 3), Eigen::VectorXd::Zero(1),
                   Eigen::VectorXd::Zero(1)};
  cyl.center << 6.0, 0.0, -1.0;
  cyl.size << 0.4, 0.4, 5.0;
  const Sweep s = levelSweep(16, 1800, Vec3(0, 0, 1));
  const CastResult r = castSweep({cyl}, flatGround(), s, {});
  const int row = 8, col = 899;  // elevation +1 deg, azimuth just above 0
  const double az = s.azimuth_rad(col), el = s.elevation_rad(row);
  const double perp = 6.0 * std::sin(az);
  const double expected = (6.0 * std::cos(az) - std::sqrt(0.16 - perp * perp)) / std::cos(el);
  EXPECT_NEAR(r.range_m(row * 1800 + col), expected, 1e-9);
  EXPECT_EQ(r.set(row * 1800 + col), 0);
  // The lowest beam meets the flat ground 1 m below at 1 / sin(15 deg).
  EXPECT_NEAR(r.range_m(0), 1.0 / std::sin(15 * kPi / 180), 1e-6);
  EXPECT_EQ(r.set(0), CastResult::kGround);
}

TEST(SimRaycast, GroundCrossingOnSlopedGrid) {
  HeightGrid g{RowMatX(50, 50), 0.0, 0.0, 1.0};
  for (int i = 0; i < 50; ++i)
    for (int j = 0; j < 50; ++j) g.heights_m(i, j) = 0.05 * i + 0.02 * std::sin(0.7 * j);
  const HeightField f(g);
  const Vec3 o(5, 20, 3), d = Vec3(1, 0.2, -0.15).normalized();
  const double r = f.intersect(o, d, 100);
  ASSERT_TRUE(std::isfinite(r));
  const Vec3 p = o + r * d;
  EXPECT_NEAR(p.z(), f.height(p.x(), p.y()), 1e-6);
  EXPECT_FALSE(std::isfinite(f.intersect(o, Vec3(0, 0, 1), 100)));
}

TEST(SimRaycast, PorousCrownStopsBeamsInsideOrLetsThemThrough) {
  PrimitiveSet crown{Shape::kEllipsoid, RowMat3(1, 3), RowMat3(1, 3), Eigen::VectorXd::Zero(1),
                     Eigen::VectorXd::Constant(1, 1.0)};
  crown.center << 4.0, 0.0, 1.0;
  crown.size << 1.0, 1.0, 1.0;
  const Sweep s = levelSweep(16, 1800, Vec3(0, 0, 1));
  const CastResult porous = castSweep({crown}, flatGround(), s, {true, 1});
  const CastResult solid = castSweep({crown}, flatGround(), s, {false, 1});
  int inside = 0, through = 0;
  for (Eigen::Index i = 0; i < solid.range_m.size(); ++i) {
    if (solid.set(i) != 0) continue;
    if (porous.set(i) == 0) {
      EXPECT_GE(porous.range_m(i), solid.range_m(i) - 1e-9);
      inside += porous.range_m(i) > solid.range_m(i) + 0.05;
    } else {
      ++through;
    }
  }
  EXPECT_GT(inside, 50);
  EXPECT_GT(through, 5);
}

TEST(SimRaycast, RejectsInconsistentInput) {
  Sweep s = levelSweep(4, 10, Vec3(0, 0, 1));
  s.origins.resize(3, 3);
  EXPECT_THROW(castSweep({}, flatGround(), s, {}), InvalidInput);
}

}  // namespace
}  // namespace legofn::sim
