#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "legofn/util/kdtree.hpp"
#include "legofn/util/voxel_grid.hpp"

using legofn::KdTree;
using legofn::PointCloud;
using legofn::Vec3;

namespace {
PointCloud random_cloud(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  PointCloud c(static_cast<std::size_t>(n));
  for (auto& p : c) p = Vec3(u(rng), u(rng), u(rng));
  return c;
}
}  // namespace

TEST(KdTree, KnnMatchesBruteForce) {
  const PointCloud cloud = random_cloud(2000, 1);
  const PointCloud queries = random_cloud(50, 2);
  KdTree tree(cloud);
  for (const Vec3& q : queries) {
    std::vector<double> d(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) d[i] = (cloud[i] - q).squaredNorm();
    std::vector<double> sorted = d;
    std::sort(sorted.begin(), sorted.end());
    std::size_t idx[5];
    double sq[5];
    ASSERT_EQ(tree.knn(q, 5, idx, sq), 5u);
    for (int k = 0; k < 5; ++k) {
      EXPECT_DOUBLE_EQ(sq[k], sorted[static_cast<std::size_t>(k)]);
      EXPECT_DOUBLE_EQ(d[idx[k]], sq[k]);
    }
  }
}

TEST(KdTree, RadiusMatchesBruteForce) {
  const PointCloud cloud = random_cloud(2000, 3);
  KdTree tree(cloud);
  const Vec3 q(1.0, -2.0, 0.5);
  std::vector<std::size_t> idx;
  std::vector<double> sq;
  tree.radius(q, 3.0, idx, sq);
  std::size_t expected = 0;
  for (const Vec3& p : cloud) expected += (p - q).norm() <= 3.0;
  EXPECT_EQ(idx.size(), expected);
  for (std::size_t i = 0; i < idx.size(); ++i) EXPECT_LE(std::sqrt(sq[i]), 3.0);
}

TEST(KdTree, EmptyTreeFindsNothing) {
  const PointCloud empty;
  KdTree tree(empty);
  std::size_t i;
  double d;
  EXPECT_FALSE(tree.nearest(Vec3::Zero(), i, d));
}

TEST(VoxelGrid, OnePointPerVoxelAtCentroid) {
  PointCloud c = {Vec3(0.1, 0.1, 0.1), Vec3(0.3, 0.3, 0.3), Vec3(1.5, 0.2, 0.2)};
  const PointCloud out = legofn::voxel_downsample(c, 1.0);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_TRUE(out[0].isApprox(Vec3(0.2, 0.2, 0.2)));
  EXPECT_TRUE(out[1].isApprox(Vec3(1.5, 0.2, 0.2)));
  EXPECT_EQ(legofn::voxel_downsample(c, 0.0).size(), 3u);
}
