// The incremental sub-map and the voxel map under it: the same voxels and centroids as
// downsampling everything again, whatever entered and left; the capped downsampling.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "legofn/core/error.hpp"
#include "legofn/mapping/submap_window.hpp"
#include "legofn/util/voxel_grid.hpp"

namespace legofn {
namespace {

PointCloud random_cloud(std::mt19937& rng, int n, double extent_m) {
  std::uniform_real_distribution<double> u(-extent_m, extent_m);
  PointCloud c;
  for (int i = 0; i < n; ++i) c.emplace_back(u(rng), u(rng), 0.2 * u(rng));
  return c;
}

/// Both clouds hold the same points up to `tol` (order ignored).
void expect_same_points(PointCloud a, PointCloud b, double tol) {
  ASSERT_EQ(a.size(), b.size());
  auto less = [](const Vec3& p, const Vec3& q) {
    return std::lexicographical_compare(p.data(), p.data() + 3, q.data(), q.data() + 3);
  };
  std::sort(a.begin(), a.end(), less);
  std::sort(b.begin(), b.end(), less);
  for (size_t i = 0; i < a.size(); ++i) ASSERT_LE((a[i] - b[i]).norm(), tol) << i;
}

TEST(VoxelMap, AddAndRemoveEqualDownsamplingWhatIsLeft) {
  for (unsigned seed : {1u, 2u}) {
    std::mt19937 rng(seed);
    const PointCloud a = random_cloud(rng, 3000, 5.0), b = random_cloud(rng, 3000, 5.0),
                     c = random_cloud(rng, 3000, 8.0);
    VoxelMap map(0.4);
    map.add(a);
    map.add(b);
    map.remove(a);
    map.add(c);
    PointCloud bc = b;
    bc.insert(bc.end(), c.begin(), c.end());
    // Sums of a few points of magnitude < 10 m after one subtraction: rounding ~1e-15 m.
    expect_same_points(map.centroids(), voxel_downsample(bc, 0.4), 1e-12);
    EXPECT_EQ(map.size(), voxel_downsample(bc, 0.4).size());
    map.remove(b);
    map.remove(c);
    EXPECT_EQ(map.size(), 0u);
    EXPECT_TRUE(map.centroids().empty());
  }
}

TEST(VoxelMap, RejectsNonPositiveResolution) { EXPECT_THROW(VoxelMap(0.0), InvalidInput); }

TEST(VoxelGrid, CappedDownsamplingMeetsTheBudgetAndLeavesSmallCloudsAlone) {
  std::mt19937 rng(3);
  const PointCloud cloud = random_cloud(rng, 20000, 10.0);
  const PointCloud plain = voxel_downsample(cloud, 0.2);
  // Under the budget: exactly the plain downsampling.
  expect_same_points(voxel_downsample_capped(cloud, 0.2, static_cast<int>(plain.size())), plain,
                     0.0);
  for (int budget : {1000, 3000}) {
    const PointCloud capped = voxel_downsample_capped(cloud, 0.2, budget);
    EXPECT_LE(capped.size(), static_cast<size_t>(budget));
    // Not far below it either: each step enlarges the voxel by at most sqrt of the excess,
    // so the cloud keeps a good part of the budget (a third, allowing for edge effects).
    EXPECT_GT(capped.size(), static_cast<size_t>(budget / 3));
  }
  EXPECT_EQ(voxel_downsample_capped(cloud, 0.2, 0).size(), plain.size());  // no cap
}

std::vector<Keyframe> drive(std::mt19937& rng, int n) {
  std::vector<Keyframe> keyframes(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    Keyframe& kf = keyframes[static_cast<size_t>(i)];
    kf.T_world_lidar.translation() = Vec3(1.3 * i, 0.1 * i, 0.0);
    kf.T_world_lidar.linear() = Eigen::AngleAxisd(0.05 * i, Vec3::UnitZ()).toRotationMatrix();
    kf.edge = random_cloud(rng, 300, 6.0);
    kf.surf = random_cloud(rng, 600, 6.0);
  }
  return keyframes;
}

void expect_same_submap(const SubMap& a, const SubMap& b) {
  // World coordinates up to ~60 m, sums of a few points, a few add/remove: rounding < 1e-12 m.
  expect_same_points(a.edge(), b.edge(), 1e-9);
  expect_same_points(a.surf(), b.surf(), 1e-9);
}

TEST(SubMapWindow, SlidingWindowEqualsRebuildingIt) {
  for (unsigned seed : {4u, 5u}) {
    std::mt19937 rng(seed);
    const std::vector<Keyframe> all = drive(rng, 30);
    MappingConfig config;
    config.submap_keyframes = 7;
    SubMapWindow window;
    std::vector<Keyframe> keyframes;
    for (const Keyframe& kf : all) {
      keyframes.push_back(kf);
      expect_same_submap(*window.update(keyframes, config),
                         *SubMap::from_keyframes(keyframes, config));
    }
  }
}

TEST(SubMapWindow, APoseCorrectionRebuildsFromTheCorrectedPoses) {
  std::mt19937 rng(6);
  std::vector<Keyframe> keyframes = drive(rng, 12);
  MappingConfig config;
  config.submap_keyframes = 5;
  SubMapWindow window;
  window.update(keyframes, config);
  // A loop closure moves the keyframes in the window by a few centimetres.
  for (Keyframe& kf : keyframes) kf.T_world_lidar.translation() += Vec3(0.03, -0.02, 0.01);
  keyframes.push_back(drive(rng, 13).back());
  expect_same_submap(*window.update(keyframes, config), *SubMap::from_keyframes(keyframes, config));
  // And a change of configuration between calls is followed too.
  config.keyframes.surf_voxel_m = 0.8;
  config.submap_keyframes = 3;
  expect_same_submap(*window.update(keyframes, config), *SubMap::from_keyframes(keyframes, config));
}

}  // namespace
}  // namespace legofn
