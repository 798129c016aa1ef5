#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <optional>

#include "legofn/core/error.hpp"
#include "legofn/dynamic/dynamic_removal.hpp"

using legofn::PointCloud;
using legofn::Pose;
using legofn::Vec3;

namespace {

struct Box {
  Vec3 lo, hi;
  int label;
};

legofn::SensorModel sensor16() {
  legofn::SensorModel s;
  for (int i = 0; i < 16; ++i) s.vertical_angles_rad.push_back((-15.0 + 2.0 * i) * M_PI / 180.0);
  s.columns = 900;
  return s;
}

// Ray/box slab test: distance to the first hit, if any.
std::optional<double> hit(const Vec3& dir, const Box& b) {
  double t0 = 0.0, t1 = std::numeric_limits<double>::max();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(dir[a]) < 1e-12) {
      if (0.0 < b.lo[a] || 0.0 > b.hi[a]) return std::nullopt;
      continue;
    }
    double ta = b.lo[a] / dir[a], tb = b.hi[a] / dir[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1 || t0 <= 0.0) return std::nullopt;
  return t0;
}

// Casts every beam of the sensor at a sensor at the origin against boxes; returns points+labels.
void scan(const std::vector<Box>& boxes, PointCloud& pts, std::vector<int>& labels) {
  const legofn::SensorModel s = sensor16();
  for (double el : s.vertical_angles_rad) {
    for (int c = 0; c < s.columns; ++c) {
      const double az = -M_PI + (c + 0.5) * 2.0 * M_PI / s.columns;
      const Vec3 dir(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      double best = 1e9;
      int label = -1;
      for (const Box& b : boxes) {
        if (auto t = hit(dir, b); t && *t < best) {
          best = *t;
          label = b.label;
        }
      }
      if (label < 0) continue;
      pts.push_back(best * dir);
      labels.push_back(label);
    }
  }
}

}  // namespace

TEST(DynamicRemoval, MovingPeopleRemovedStaticObjectsKept) {
  const Box wall{Vec3(10, -3, -1), Vec3(10.5, 3, 2), 1};
  const Box pole{Vec3(5, 3, -1), Vec3(5.4, 3.4, 2), 2};
  const Box person{Vec3(5, -0.3, -1), Vec3(5.4, 0.3, 0.8), 3};  // only in the current scan
  // Only in the current scan too, where the previous beams found nothing (no wall behind).
  const Box person_in_open{Vec3(5, -6.3, -1), Vec3(5.4, -5.7, 0.8), 4};
  PointCloud prev, cur;
  std::vector<int> prev_labels, cur_labels;
  scan({wall, pole}, prev, prev_labels);
  scan({wall, pole, person, person_in_open}, cur, cur_labels);

  const legofn::KdTree submap(prev);  // world = both LiDAR frames here
  legofn::DynamicObjectFilter filter(sensor16(), {});
  const auto dyn = filter.find_dynamic(cur, cur_labels, Pose::Identity(), &submap,
                                       {{legofn::RangeLookup(sensor16(), prev), Pose::Identity()}});
  int removed[5] = {0, 0, 0, 0, 0}, total[5] = {0, 0, 0, 0, 0};
  for (std::size_t i = 0; i < cur.size(); ++i) {
    ++total[cur_labels[i]];
    removed[cur_labels[i]] += dyn[i];
  }
  ASSERT_GT(total[3], 10);
  ASSERT_GT(total[4], 10);
  EXPECT_EQ(removed[3], total[3]);  // the person in front of the wall
  EXPECT_EQ(removed[4], total[4]);  // the person in the open
  EXPECT_EQ(removed[1], 0);         // wall
  EXPECT_EQ(removed[2], 0);         // pole
}

TEST(DynamicRemoval, NewlySeenObjectThatWasHiddenIsKept) {
  // The previous keyframe, 8 m to the left, had a tank between it and the shed: the shed is new
  // in the current view (no support) but was never seen through, so it stays.
  const Box tank{Vec3(2, 5.5, -1), Vec3(3, 7.5, 2), 1};
  const Box shed{Vec3(5, 4.5, -1), Vec3(6, 6, 1), 2};
  const Vec3 prev_position(0, 8, 0);
  const auto shifted = [&](Box b) {
    b.lo -= prev_position;
    b.hi -= prev_position;
    return b;
  };
  PointCloud prev_lidar, cur;
  std::vector<int> prev_labels, cur_labels;
  scan({shifted(tank), shifted(shed)}, prev_lidar, prev_labels);
  scan({tank, shed}, cur, cur_labels);
  int prev_shed = 0;
  for (int l : prev_labels) prev_shed += l == 2;
  ASSERT_EQ(prev_shed, 0);  // hidden behind the tank

  Pose T_world_prev = Pose::Identity();
  T_world_prev.translation() = prev_position;
  PointCloud prev_world;
  for (const Vec3& p : prev_lidar) prev_world.push_back(T_world_prev * p);
  const legofn::KdTree submap(prev_world);
  legofn::DynamicObjectFilter filter(sensor16(), {});
  const auto dyn =
      filter.find_dynamic(cur, cur_labels, Pose::Identity(), &submap,
                          {{legofn::RangeLookup(sensor16(), prev_lidar), T_world_prev}});
  int shed_points = 0;
  for (std::size_t i = 0; i < cur.size(); ++i) {
    shed_points += cur_labels[i] == 2;
    EXPECT_FALSE(dyn[i]) << "label " << cur_labels[i];
  }
  ASSERT_GT(shed_points, 10);
}

TEST(DynamicRemoval, NoReturnIsFreeOnlyWithoutNeighbouringReturns) {
  const legofn::SensorModel s = sensor16();
  const double el = 1.0 * M_PI / 180.0;  // a beam of sensor16
  const auto at = [&](int column, double range_m) {
    const double az = -M_PI + (column + 0.5) * 2.0 * M_PI / s.columns;
    return Vec3(range_m * std::cos(el) * std::cos(az), range_m * std::cos(el) * std::sin(az),
                range_m * std::sin(el));
  };
  // Porous crown: beams 99 and 101 hit it at 5 m, beam 100 passed through to the sky.
  const legofn::RangeLookup speckle(s, {at(99, 5.0), at(101, 5.0)});
  EXPECT_FALSE(speckle.seen_through(at(100, 5.0), 0.6, 1, 40.0));
  EXPECT_TRUE(speckle.seen_through(at(100, 5.0), 0.6, 0, 40.0));  // the pixel alone is empty
  // Neighbours far behind (returns beyond the point) do not block: the gap is real.
  const legofn::RangeLookup gap(s, {at(99, 20.0), at(101, 20.0)});
  EXPECT_TRUE(gap.seen_through(at(100, 5.0), 0.6, 1, 40.0));
  EXPECT_FALSE(gap.seen_through(at(100, 5.0), 0.6, 1, 4.0));   // beyond the no-return range
  EXPECT_TRUE(gap.seen_through(at(99, 5.0), 0.6, 1, 4.0));     // a longer return counts anyway
  EXPECT_FALSE(gap.seen_through(at(99, 19.8), 0.6, 1, 40.0));  // the return is at the point
}

TEST(DynamicRemoval, DisabledOrNoPreviousRemovesNothing) {
  PointCloud cur;
  std::vector<int> labels;
  scan({{Vec3(5, -0.3, -1), Vec3(5.4, 0.3, 0.8), 1}}, cur, labels);
  legofn::DynamicRemovalConfig off;
  off.enabled = false;
  const PointCloud prev = cur;
  for (const auto& cfg : {off, legofn::DynamicRemovalConfig{}}) {
    legofn::DynamicObjectFilter f(sensor16(), cfg);
    std::vector<legofn::PreviousView> views;
    if (!cfg.enabled) views.push_back({legofn::RangeLookup(sensor16(), prev), Pose::Identity()});
    const auto d = f.find_dynamic(cur, labels, Pose::Identity(), nullptr, views);
    for (bool b : d) EXPECT_FALSE(b);
  }
}

TEST(DynamicRemoval, LabelCountMismatchThrows) {
  legofn::DynamicObjectFilter f(sensor16(), {});
  EXPECT_THROW(f.find_dynamic({Vec3(1, 0, 0)}, {}, Pose::Identity(), nullptr, {}),
               legofn::InvalidInput);
}

TEST(DynamicRemoval, RemovesFlaggedPointsAndTheFeaturesOnThem) {
  legofn::ScanFeatures f;
  f.segmented = {Vec3(5, 0, 0), Vec3(5, 0.1, 0), Vec3(10, 3, 0), Vec3(10, 3.1, 0)};
  f.segmented_label = {1, 1, 2, 2};
  f.edge_less_sharp = {Vec3(5.05, 0.05, 0), Vec3(10, 3.05, 0)};  // on the mover, on the wall
  f.edge_less_sharp_row = {3, 4};
  f.planar_less_flat = {Vec3(5, 0, -0.2), Vec3(5, 2, -1)};  // at the mover's feet, elsewhere
  f.planar_less_flat_row = {0, 1};
  f.edge_sharp = f.edge_less_sharp;  // odometry-only sets are left alone
  PointCloud removed;
  const auto kept = legofn::remove_dynamic_points(f, {true, true, false, false}, 0.3, removed);
  ASSERT_EQ(removed.size(), 2u);
  EXPECT_TRUE(removed[0].isApprox(Vec3(5, 0, 0)));
  ASSERT_EQ(kept.segmented.size(), 2u);
  EXPECT_EQ(kept.segmented_label, (std::vector<int>{2, 2}));
  ASSERT_EQ(kept.edge_less_sharp.size(), 1u);
  EXPECT_TRUE(kept.edge_less_sharp[0].isApprox(Vec3(10, 3.05, 0)));
  EXPECT_EQ(kept.edge_less_sharp_row, (std::vector<int>{4}));
  ASSERT_EQ(kept.planar_less_flat.size(), 1u);
  EXPECT_EQ(kept.planar_less_flat_row, (std::vector<int>{1}));
  EXPECT_EQ(kept.edge_sharp.size(), 2u);
  EXPECT_THROW(legofn::remove_dynamic_points(f, {true}, 0.3, removed), legofn::InvalidInput);
}
