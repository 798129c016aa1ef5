#include <gtest/gtest.h>

#include <cmath>

#include "sim/foliage.hpp"

namespace legofn::sim::detail {
namespace {

// Rays through a 4 m slab of foliage (t_in 0, t_out 4): the free paths of many parallel rays
// are exponential with mean 1 / density (Beer-Lambert), whichever density.
TEST(SimFoliage, FreePathFollowsBeerLambert) {
  for (const double density : {1.0, 3.0}) {
    double sum = 0.0;
    int hits = 0, rays = 0;
    for (int i = 0; i < 120; ++i) {
      for (int j = 0; j < 120; ++j, ++rays) {
        const Vec3 o(0.013 * i, 0.017 * j, -0.5);
        const LeafHit h = firstLeaf(o, Vec3::UnitZ(), 0.5, 4.5, density, 7);
        if (!h.hit) continue;
        ++hits;
        sum += h.t - 0.5;
      }
    }
    // Truncated at 4 m: the mean of the exponential below 4 m and the share passing through.
    const double passed = std::exp(-4.0 * density);
    const double mean_below = 1.0 / density - 4.0 * passed / (1.0 - passed);
    EXPECT_NEAR(static_cast<double>(rays - hits) / rays, passed, 0.01 + 0.2 * passed);
    EXPECT_NEAR(sum / hits, mean_below, 0.1 * mean_below) << "density " << density;
  }
}

// A leaf is an object: a ray from elsewhere aimed at the point where one ray met a leaf meets
// the same leaf cell, unless a leaf in front stops it or it crosses the cell too briefly.
TEST(SimFoliage, LeavesStayPutWhateverTheViewpoint) {
  int checked = 0, same = 0, same_elsewhere = 0;
  for (int i = 0; i < 400; ++i) {
    const Vec3 o(0.01 * i, 0.0, -0.3);
    const LeafHit a = firstLeaf(o, Vec3::UnitZ(), 0.3, 3.3, 2.0, 11);
    if (!a.hit) continue;
    const Vec3 p = o + a.t * Vec3::UnitZ();
    // From 0.3 m away on the side the leaf faces, aimed at p (other leaves may be in front).
    const Vec3 target = p + 1e-4 * a.normal;
    const Vec3 o2 = target + 0.3 * (a.normal + Vec3(0.3, 0.2, 0.0)).normalized();
    const Vec3 d2 = (target - o2).normalized();
    const double t_far = (target - o2).norm() + 0.01;
    const LeafHit b = firstLeaf(o2, d2, 0.0, t_far, 2.0, 11);
    const LeafHit other = firstLeaf(o2, d2, 0.0, t_far, 2.0, 12);  // another crown's leaves
    ++checked;
    if (b.hit && (o2 + b.t * d2 - p).norm() < 0.06) ++same;  // the same leaf cell
    if (other.hit && (o2 + other.t * d2 - p).norm() < 0.06) ++same_elsewhere;
  }
  ASSERT_GT(checked, 100);
  // Reaching it: exp(-0.6) = 0.55, then stopping in its cell. Leaves drawn anew for each ray
  // would stop it within 6 cm of the point only by chance, as the other crown's leaves do.
  EXPECT_GT(static_cast<double>(same) / checked, 0.2);
  EXPECT_LT(same_elsewhere, same / 2);
}

TEST(SimFoliage, NoLeavesWithoutDensityOrPath) {
  EXPECT_FALSE(firstLeaf(Vec3::Zero(), Vec3::UnitX(), 0.0, 5.0, 0.0, 1).hit);
  EXPECT_FALSE(firstLeaf(Vec3::Zero(), Vec3::UnitX(), 2.0, 1.0, 3.0, 1).hit);
}

}  // namespace
}  // namespace legofn::sim::detail
