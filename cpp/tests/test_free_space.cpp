// Free space as voxels and the final pass of dynamic-object removal, on scenes cast from boxes:
// movers through a static scene, trees swaying in wind, a vehicle parked and then gone.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <optional>
#include <random>

#include "legofn/core/error.hpp"
#include "legofn/dynamic/final_pass.hpp"
#include "legofn/dynamic/free_space_map.hpp"

using legofn::PointCloud;
using legofn::Pose;
using legofn::Vec3;

namespace {

struct Box {
  Vec3 lo, hi;
  int label;  ///< 0 ground, > 0 cluster id
  bool moving = false;
};

legofn::SensorModel sensor16() {
  legofn::SensorModel s;
  for (int i = 0; i < 16; ++i) s.vertical_angles_rad.push_back((-15.0 + 2.0 * i) * M_PI / 180.0);
  s.columns = 900;
  return s;
}

std::optional<double> hit(const Vec3& o, const Vec3& dir, const Box& b) {
  double t0 = 0.0, t1 = std::numeric_limits<double>::max();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(dir[a]) < 1e-12) {
      if (o[a] < b.lo[a] || o[a] > b.hi[a]) return std::nullopt;
      continue;
    }
    double ta = (b.lo[a] - o[a]) / dir[a], tb = (b.hi[a] - o[a]) / dir[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1 || t0 <= 0.0) return std::nullopt;
  return t0;
}

/// One keyframe: a sensor at `origin` (no rotation) scanning the boxes within 50 m.
struct View {
  Pose T_world_lidar = Pose::Identity();
  PointCloud points_lidar;
  std::vector<int> labels;
  std::vector<bool> moving;
};

View scan_from(const Vec3& origin, const std::vector<Box>& boxes) {
  View v;
  v.T_world_lidar.translation() = origin;
  const legofn::SensorModel s = sensor16();
  for (double el : s.vertical_angles_rad) {
    for (int c = 0; c < s.columns; ++c) {
      const double az = -M_PI + (c + 0.5) * 2.0 * M_PI / s.columns;
      const Vec3 dir(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      double best = 50.0;
      const Box* first = nullptr;
      for (const Box& b : boxes)
        if (auto t = hit(origin, dir, b); t && *t < best) best = *t, first = &b;
      if (!first) continue;
      v.points_lidar.push_back(best * dir);
      v.labels.push_back(first->label);
      v.moving.push_back(first->moving);
    }
  }
  return v;
}

/// Ground (sensor 1 m above it) and two tree rows 3 m either side, boxes off the voxel grid.
std::vector<Box> orchard(double sway_m = 0.0, unsigned seed = 0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-sway_m, sway_m);
  std::vector<Box> boxes{{Vec3(-60, -60, -1.13), Vec3(60, 60, -1.03), 0}};
  int id = 1;
  for (double y : {-3.07, 3.07})
    for (double x = -8.93; x < 30.0; x += 2.51) {
      boxes.push_back({Vec3(x - 0.13, y - 0.13, -1.03), Vec3(x + 0.13, y + 0.13, 0.2), id++});
      const Vec3 d(u(rng), u(rng), 0.0);  // the crown sways, the trunk stays
      boxes.push_back({Vec3(x - 0.71, y - 0.71, 0.2) + d, Vec3(x + 0.71, y + 0.71, 2.3) + d, id++});
    }
  return boxes;
}

Box person(double x, double y, int id) {
  return {Vec3(x - 0.27, y - 0.23, -1.03), Vec3(x + 0.23, y + 0.27, 0.77), id, true};
}

struct Counts {
  int dynamic = 0, dynamic_removed = 0, static_removed = 0, static_points = 0;
};

/// Runs the final pass over the views (keyframes), with the beams of `between` (scans between
/// keyframes, not judged); counts removed points by what they really are.
Counts final_pass_counts(const std::vector<View>& views, const legofn::DynamicRemovalConfig& config,
                         const std::vector<View>& between = {}) {
  const legofn::SensorModel s = sensor16();
  std::vector<legofn::KeyframeBeams> beams, between_beams;
  std::vector<Pose> between_poses;
  for (const View& v : between) {
    between_beams.push_back(
        legofn::make_beams(legofn::RangeLookup(s, v.points_lidar), v.points_lidar, config));
    between_poses.push_back(v.T_world_lidar);
  }
  std::vector<legofn::KeyframeClusters> clusters;
  std::vector<Pose> poses;
  for (const View& v : views) {
    beams.push_back(
        legofn::make_beams(legofn::RangeLookup(s, v.points_lidar), v.points_lidar, config));
    legofn::DynamicRemovalConfig all = config;
    all.final_max_points = 0;  // keep every point: each one is counted below
    clusters.push_back(legofn::make_clusters(v.points_lidar, v.labels, all));
    poses.push_back(v.T_world_lidar);
  }
  const std::vector<PointCloud> removed =
      legofn::final_pass(beams, clusters, poses, config, between_beams, between_poses);
  Counts n;
  for (std::size_t k = 0; k < views.size(); ++k) {
    const View& v = views[k];
    // make_clusters keeps the labelled (> 0) points in order; removed is a subsequence of them.
    std::size_t r = 0;
    for (std::size_t i = 0; i < v.points_lidar.size(); ++i) {
      if (v.labels[i] <= 0) continue;
      const bool gone = r < removed[k].size() && removed[k][r] == v.points_lidar[i];
      if (gone) ++r;
      if (v.moving[i]) {
        ++n.dynamic;
        n.dynamic_removed += gone;
      } else {
        ++n.static_points;
        n.static_removed += gone;
      }
    }
    EXPECT_EQ(r, removed[k].size());
  }
  return n;
}

}  // namespace

TEST(FreeSpaceMap, BeamsMarkWhatTheyPassedNotWhereTheyEnded) {
  legofn::FreeSpaceMap map(0.2, 0.4);
  map.insert(Vec3(0.05, 0.05, 0.05), {Vec3(10.05, 0.05, 0.05), Vec3(5.05, 1.05, 0.05)}, {}, 3);
  EXPECT_TRUE(map.seen_through(Vec3(2.0, 0.1, 0.1)));
  EXPECT_TRUE(map.seen_through(Vec3(9.3, 0.1, 0.1)));
  EXPECT_FALSE(map.seen_through(Vec3(9.8, 0.1, 0.1)));     // within the hit margin
  EXPECT_FALSE(map.seen_through(Vec3(10.1, 0.1, 0.1)));    // the return itself
  EXPECT_FALSE(map.seen_through(Vec3(2.0, 3.0, 0.1)));     // no beam there
  EXPECT_FALSE(map.seen_through(Vec3(2.0, 0.1, 0.1), 4));  // too old for the query
  map.forget_before(4);
  EXPECT_EQ(map.size(), 0u);
  // A voxel another beam of the same scan ended in stays occupied (a porous crown).
  legofn::FreeSpaceMap crown(0.2, 0.0);
  crown.insert(Vec3(0.05, 0.05, 0.05), {Vec3(10.05, 0.05, 0.05), Vec3(4.05, 0.05, 0.05)}, {}, 0);
  EXPECT_FALSE(crown.seen_through(Vec3(4.05, 0.05, 0.05)));
  EXPECT_TRUE(crown.seen_through(Vec3(6.05, 0.05, 0.05)));
  // No return: traced to its end.
  legofn::FreeSpaceMap sky(0.2, 0.4);
  sky.insert(Vec3::Zero(), {}, {Vec3(0.0, 0.0, 5.0)}, 0);
  EXPECT_TRUE(sky.seen_through(Vec3(0.05, 0.05, 4.7)));
  EXPECT_THROW(legofn::FreeSpaceMap(0.0, 0.4), legofn::InvalidInput);
}

TEST(FreeSpaceMap, CountsTheScansThatPassedAVoxelAndThoseWithAReturnInIt) {
  legofn::FreeSpaceMap map(0.2, 0.4);
  const Vec3 origin(0.0, 0.1, 0.1), leaf(10.1, 0.1, 0.1), behind(20.1, 0.1, 0.1);
  for (int k = 0; k < 3; ++k) map.insert(origin, {leaf}, {}, k);  // three scans hit the leaf
  map.insert(origin, {behind}, {}, 3);                            // one sees through
  EXPECT_EQ(map.hit_scans(leaf), 3);
  EXPECT_EQ(map.passed_scans(leaf), 1);
  EXPECT_EQ(map.passed_scans(Vec3(5.1, 0.1, 0.1)), 4);
  EXPECT_TRUE(map.seen_through(leaf));
  EXPECT_FALSE(map.mostly_seen_through(leaf, false, 1.0));  // outvoted by the hits
  EXPECT_TRUE(map.mostly_seen_through(leaf, false, 0.3));
  for (int k = 4; k < 6; ++k) map.insert(origin, {behind}, {}, k);
  EXPECT_EQ(map.passed_scans(leaf), 3);
  EXPECT_TRUE(map.mostly_seen_through(leaf, false, 1.0));
  EXPECT_FALSE(map.mostly_seen_through(Vec3(2.0, 3.0, 0.1), false, 0.0));  // no beam there
}

TEST(FinalPass, PeopleWalkingThroughTheRowsAreRemovedTreesKept) {
  std::vector<View> views;
  for (int k = 0; k < 12; ++k) {
    std::vector<Box> boxes = orchard();
    boxes.push_back(person(4.0 + 0.9 * k, 1.5, 900));    // along the row, faster than the robot
    boxes.push_back(person(12.0, -6.0 + 1.0 * k, 901));  // across the rows
    boxes.push_back(person(0.6 * k + 2.0, -1.6, 902));   // beside the robot at its speed
    views.push_back(scan_from(Vec3(0.6 * k, 0.0, 0.0), boxes));
  }
  const Counts n = final_pass_counts(views, legofn::DynamicRemovalConfig{});
  ASSERT_GT(n.dynamic, 500);
  EXPECT_GE(n.dynamic_removed, 0.95 * n.dynamic) << n.dynamic_removed << " of " << n.dynamic;
  EXPECT_LE(n.static_removed, 0.001 * n.static_points) << n.static_removed;
}

TEST(FinalPass, CrownsSwayingInTheWindStay) {
  std::vector<View> views;
  for (int k = 0; k < 12; ++k)
    views.push_back(scan_from(Vec3(0.6 * k, 0.0, 0.0), orchard(0.08, static_cast<unsigned>(k))));
  const Counts n = final_pass_counts(views, legofn::DynamicRemovalConfig{});
  ASSERT_GT(n.static_points, 10000);
  EXPECT_EQ(n.static_removed, 0);
}

TEST(FinalPass, AVehicleParkedAndThenGoneIsRemovedOnceItsSpaceIsSeenEmpty) {
  const Box vehicle{Vec3(8.07, -2.2, -1.03), Vec3(11.87, -0.5, 0.77), 950, true};
  std::vector<View> parked, then_gone;
  for (int k = 0; k < 12; ++k) {
    std::vector<Box> boxes = orchard();
    if (k < 6) boxes.push_back(vehicle);
    (k < 6 ? parked : then_gone).push_back(scan_from(Vec3(0.6 * k, 0.0, 0.0), boxes));
  }
  // While it stands there, nothing says it moves.
  EXPECT_EQ(final_pass_counts(parked, legofn::DynamicRemovalConfig{}).dynamic_removed, 0);
  std::vector<View> all = parked;
  all.insert(all.end(), then_gone.begin(), then_gone.end());
  const Counts n = final_pass_counts(all, legofn::DynamicRemovalConfig{});
  ASSERT_GT(n.dynamic, 500);
  EXPECT_GE(n.dynamic_removed, 0.95 * n.dynamic) << n.dynamic_removed << " of " << n.dynamic;
  EXPECT_EQ(n.static_removed, 0);
}

TEST(FinalPass, ScansBetweenKeyframesSeeTheSpaceAMoverLeft) {
  // The keyframes all saw the vehicle; only the scans after them saw its place empty.
  const Box vehicle{Vec3(8.07, -2.2, -1.03), Vec3(11.87, -0.5, 0.77), 950, true};
  std::vector<View> keyframes, between;
  for (int k = 0; k < 12; ++k) {
    std::vector<Box> boxes = orchard(0.08, static_cast<unsigned>(k));
    if (k < 6) boxes.push_back(vehicle);
    (k < 6 ? keyframes : between).push_back(scan_from(Vec3(0.6 * k, 0.0, 0.0), boxes));
  }
  EXPECT_EQ(final_pass_counts(keyframes, legofn::DynamicRemovalConfig{}).dynamic_removed, 0);
  const Counts n = final_pass_counts(keyframes, legofn::DynamicRemovalConfig{}, between);
  ASSERT_GT(n.dynamic, 500);
  EXPECT_GE(n.dynamic_removed, 0.95 * n.dynamic) << n.dynamic_removed << " of " << n.dynamic;
  EXPECT_EQ(n.static_removed, 0);  // the swaying crowns stay
}

TEST(FinalPass, AFewScansThroughACrownDoNotOutvoteTheScansThatHitIt) {
  // A static crown the beams of two scans in twelve passed (gaps in porous foliage): without
  // the vote it is taken for a mover, with it it stays.
  const Box crown{Vec3(6.07, 1.23, -0.53), Vec3(7.27, 2.43, 0.77), 960, false};  // off the grid
  std::vector<View> views;
  for (int k = 0; k < 12; ++k) {
    std::vector<Box> boxes = orchard();
    if (k != 3 && k != 9) boxes.push_back(crown);
    views.push_back(scan_from(Vec3(0.6 * k, 0.0, 0.0), boxes));
  }
  legofn::DynamicRemovalConfig no_vote;
  no_vote.final_min_passed_per_hit = 0.0;
  const Counts without = final_pass_counts(views, no_vote);
  ASSERT_GT(without.static_points, 10000);
  EXPECT_GT(without.static_removed, 100);
  EXPECT_EQ(final_pass_counts(views, legofn::DynamicRemovalConfig{}).static_removed, 0);
}

TEST(FinalPass, ARemovedPointTakesNoNeighbourBeyondTheRadius) {
  const PointCloud removed{Vec3(0, 0, 0), Vec3(5, 0, 0)};
  PointCloud map;
  for (double d = 0.0; d < 1.0; d += 0.01) {
    map.emplace_back(d, 0.0, 0.0);
    map.emplace_back(5.0, d, 0.0);
  }
  const double radius_m = 0.25;
  const PointCloud kept = legofn::without_near(map, removed, radius_m);
  std::size_t beyond = 0;
  for (const Vec3& p : map)
    beyond += std::min((p - removed[0]).norm(), (p - removed[1]).norm()) > radius_m;
  EXPECT_EQ(kept.size(), beyond);
  for (const Vec3& p : kept)
    EXPECT_GT(std::min((p - removed[0]).norm(), (p - removed[1]).norm()), radius_m);
  EXPECT_EQ(legofn::without_near(map, {}, radius_m).size(), map.size());
}
