#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "legofn/loop/scan_context.hpp"

using legofn::PointCloud;
using legofn::Vec3;

namespace {

// Ground plus random poles and boxes: a place with a distinctive layout.
PointCloud make_place(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-40.0, 40.0);
  std::uniform_real_distribution<double> height(1.0, 6.0);
  PointCloud cloud;
  for (int i = 0; i < 40; ++i) {
    const double x = u(rng), y = u(rng), h = height(rng);
    for (double z = -1.8; z < h - 1.8; z += 0.1) cloud.emplace_back(x, y, z);
  }
  for (double x = -40; x < 40; x += 1.0)
    for (double y = -40; y < 40; y += 1.0) cloud.emplace_back(x, y, -1.8);
  return cloud;
}

PointCloud rotate(const PointCloud& c, double yaw) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix();
  PointCloud out;
  for (const Vec3& p : c) out.push_back(R * p);
  return out;
}

}  // namespace

TEST(ScanContext, FindsRotatedRevisitAndItsYaw) {
  legofn::ScanContextDatabase db;
  for (unsigned s = 1; s <= 5; ++s) db.add(make_place(s));
  const PointCloud place3 = make_place(3);
  const double yaw = 0.7;  // query sensor turned by 0.7 rad: points appear rotated by -yaw
  const legofn::ScanContextMatch m = db.query(rotate(place3, -yaw), 5);
  EXPECT_EQ(m.index, 2);
  // The rotation is not a whole number of sectors, so bins differ at their edges; an unrelated
  // place must still be much farther.
  int shift = 0;
  const auto q = legofn::make_scan_context(rotate(place3, -yaw), {});
  const auto other = legofn::make_scan_context(make_place(4), {});
  EXPECT_LT(m.distance, 0.5 * legofn::scan_context_distance(q, other, &shift));
  EXPECT_NEAR(m.yaw_rad, yaw, 2.0 * M_PI / 60.0);
}

TEST(ScanContext, UnrelatedPlaceIsFar) {
  const auto a = legofn::make_scan_context(make_place(1), {});
  const auto b = legofn::make_scan_context(make_place(9), {});
  int shift = 0;
  EXPECT_GT(legofn::scan_context_distance(a, b, &shift), 0.2);
  EXPECT_NEAR(legofn::scan_context_distance(a, a, &shift), 0.0, 1e-12);
  EXPECT_EQ(shift, 0);
}

TEST(ScanContext, QueryExcludesRecentEntries) {
  legofn::ScanContextDatabase db;
  db.add(make_place(1));
  db.add(make_place(2));
  EXPECT_EQ(db.query(make_place(2), 1).index, 0);  // entry 1 is excluded
  EXPECT_EQ(db.query(make_place(2), 0).index, -1);
}
