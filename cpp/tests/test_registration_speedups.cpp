// The exact shortcuts behind registration's speed: the bounded KD-tree search, the warm-started
// and the certified (NearestCache) nearest neighbour, covariances computed on demand and the NDT
// grid's open-addressing table must give what the plain versions give.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <random>
#include <tuple>
#include <vector>

#include "legofn/registration/covariance.hpp"
#include "legofn/registration/ndt_grid.hpp"
#include "legofn/util/kdtree.hpp"
#include "registration/optimizer.hpp"

namespace reg = legofn::registration;
using legofn::KdTree;
using legofn::PointCloud;
using legofn::Vec3;

namespace {

/// Random points, a tenth of them duplicated (ties) and a flat patch (degenerate splits).
PointCloud cloud_with_ties(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-5.0, 5.0);
  PointCloud c;
  for (int i = 0; i < n; ++i) c.emplace_back(u(rng), u(rng), i % 3 == 0 ? 0.0 : u(rng));
  for (int i = 0; i < n / 10; ++i) c.push_back(c[static_cast<std::size_t>(i * 7 % n)]);
  return c;
}

std::vector<double> brute_sq_dists(const PointCloud& c, const Vec3& q) {
  std::vector<double> d;
  for (const Vec3& p : c) d.push_back((p - q).squaredNorm());
  return d;
}

TEST(KdTreeSearch, BoundedKnnMatchesBruteForce) {
  const PointCloud cloud = cloud_with_ties(3000, 5);
  const PointCloud queries = cloud_with_ties(40, 6);
  for (int leaf : {1, 10, 64}) {
    const KdTree tree(cloud, leaf);
    for (const Vec3& q : queries) {
      const std::vector<double> d = brute_sq_dists(cloud, q);
      std::vector<double> sorted = d;
      std::sort(sorted.begin(), sorted.end());
      for (double bound : {0.04, 1.0, 1e300}) {
        std::size_t idx[20];
        double sq[20];
        const std::size_t found = tree.knn_within(q, 20, bound, idx, sq);
        const auto inside = static_cast<std::size_t>(
            std::lower_bound(sorted.begin(), sorted.end(), bound) - sorted.begin());
        ASSERT_EQ(found, std::min<std::size_t>(20, inside));
        for (std::size_t k = 0; k < found; ++k) {
          EXPECT_EQ(sq[k], sorted[k]);
          EXPECT_EQ(d[idx[k]], sq[k]);
        }
      }
    }
  }
}

TEST(KdTreeSearch, LeafOrderIsAPermutationAndKBeyondSizeReturnsAll) {
  const PointCloud cloud = cloud_with_ties(100, 7);
  const KdTree tree(cloud, 4);
  std::vector<std::size_t> order = tree.leaf_order();
  std::sort(order.begin(), order.end());
  std::vector<std::size_t> expected(cloud.size());
  std::iota(expected.begin(), expected.end(), std::size_t{0});
  EXPECT_EQ(order, expected);
  std::vector<std::size_t> idx(200);
  std::vector<double> sq(200);
  EXPECT_EQ(tree.knn(Vec3::Zero(), 200, idx.data(), sq.data()), cloud.size());
  EXPECT_TRUE(std::is_sorted(sq.begin(), sq.begin() + static_cast<std::ptrdiff_t>(cloud.size())));
}

TEST(KdTreeSearch, WarmStartedNearestEqualsFreshSearch) {
  const PointCloud cloud = cloud_with_ties(2000, 8);
  const KdTree tree(cloud);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-6.0, 6.0);
  std::uniform_int_distribution<std::size_t> any(0, cloud.size());  // size() = no previous match
  const double gate_sq = 0.25;
  for (int t = 0; t < 500; ++t) {
    const Vec3 q(u(rng), u(rng), u(rng));
    std::size_t match = any(rng);
    reg::detail::nearest_warm_started(tree, cloud, q, gate_sq, match);
    const std::vector<double> d = brute_sq_dists(cloud, q);
    const double best = *std::min_element(d.begin(), d.end());
    if (best > gate_sq) {
      EXPECT_EQ(match, cloud.size());
    } else {
      ASSERT_LT(match, cloud.size());
      EXPECT_EQ(d[match], best);
    }
  }
}

TEST(NearestCache, EqualsFreshSearchAlongConvergingAndJumpingQueries) {
  const PointCloud cloud = cloud_with_ties(2000, 11);
  const KdTree tree(cloud);
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(-6.0, 6.0), step(-1.0, 1.0);
  const double gate = 0.5;
  const std::size_t slots = 300;
  PointCloud queries;
  for (std::size_t i = 0; i < slots; ++i) queries.emplace_back(u(rng), u(rng), u(rng));
  reg::detail::NearestCache cache;
  cache.reset(slots, cloud.size());
  std::size_t certified = 0;
  // Moves shrinking from 0.3 m to 0.3 mm, as a converging registration's, then a jump.
  for (int it = 0; it < 14; ++it) {
    const double scale = it == 12 ? 2.0 : 0.3 * std::pow(0.5, it);
    for (std::size_t i = 0; i < slots; ++i) {
      queries[i] += scale * Vec3(step(rng), step(rng), step(rng));
      certified += cache.certified(i, queries[i], cloud, gate);
      const std::size_t match = cache.update(i, queries[i], tree, cloud, gate);
      EXPECT_EQ(cache.matches()[i], match);
      const std::vector<double> d = brute_sq_dists(cloud, queries[i]);
      const double best = *std::min_element(d.begin(), d.end());
      if (best > gate * gate) {
        EXPECT_EQ(match, cloud.size()) << it << " " << i;
      } else {
        ASSERT_LT(match, cloud.size()) << it << " " << i;
        EXPECT_EQ(d[match], best) << it << " " << i;
      }
    }
  }
  // Most small moves are answered by the certificate, without a search.
  EXPECT_GT(certified, 5 * slots);
}

TEST(LazyCovariances, EqualEagerOnesAndComputeEachOnce) {
  const PointCloud cloud = cloud_with_ties(1500, 10);
  const KdTree tree(cloud);
  const auto eager = reg::estimate_covariances(cloud, tree, 20, 1);
  reg::LazyCovariances lazy(cloud, tree, 20);
  const std::vector<std::size_t> wanted = {5, 900, 5, 17, cloud.size(), 1499, 17};
  lazy.require(wanted, 2);
  EXPECT_EQ(lazy.num_computed(), 4u);  // duplicates and the no-match marker skipped
  lazy.require({900, 3}, 1);
  EXPECT_EQ(lazy.num_computed(), 5u);
  for (std::size_t i : {3ul, 5ul, 17ul, 900ul, 1499ul}) {
    EXPECT_EQ(lazy[i].covariance, eager[i].covariance);
    EXPECT_EQ(lazy[i].normal, eager[i].normal);
    EXPECT_EQ(lazy[i].roughness, eager[i].roughness);
  }
  lazy.require_all(1);
  EXPECT_EQ(lazy.num_computed(), cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) EXPECT_EQ(lazy[i].covariance, eager[i].covariance);
  reg::LazyCovariances from_eager(cloud, tree, 20, &eager);
  from_eager.require(wanted, 1);
  EXPECT_EQ(from_eager.num_computed(), 0u);
  EXPECT_EQ(from_eager[42].covariance, eager[42].covariance);
}

TEST(NdtGrid, TableFindsExactlyTheCellsABruteForceMapHolds) {
  // Thousands of cells on both sides of every axis' zero (negative keys), a third of them below
  // the 5-point minimum: every lookup must agree with a std::map of the voxel counts and means.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-20.0, 20.0);
  PointCloud points;
  for (int i = 0; i < 30000; ++i) points.emplace_back(u(rng), u(rng), 0.25 * u(rng));
  const double res = 1.3;
  using Key = std::tuple<int, int, int>;
  auto key_of = [&](const Vec3& p) {
    return Key{static_cast<int>(std::floor(p.x() / res)), static_cast<int>(std::floor(p.y() / res)),
               static_cast<int>(std::floor(p.z() / res))};
  };
  std::map<Key, std::pair<int, Vec3>> cells;
  for (const Vec3& p : points) {
    auto& c = cells.try_emplace(key_of(p), 0, Vec3::Zero()).first->second;  // Eigen: no zero-init
    ++c.first;
    c.second += p;
  }
  std::size_t full = 0;
  for (const auto& [k, c] : cells) full += c.first >= 5 ? 1 : 0;
  const reg::NdtGrid grid(points, res, 5);
  ASSERT_EQ(grid.size(), full);
  ASSERT_GT(full, 1000u);
  ASSERT_LT(full, cells.size());
  const reg::NdtGrid::Cell* found[7];
  const PointCloud queries = cloud_with_ties(4000, 12);  // inside, outside and on empty cells
  for (const Vec3& q : queries) {
    const Vec3 p(4.0 * q.x(), 4.0 * q.y(), q.z());
    const auto it = cells.find(key_of(p));
    const bool expected = it != cells.end() && it->second.first >= 5;
    ASSERT_EQ(grid.lookup(p, false, found), expected ? 1 : 0);
    if (expected) {
      EXPECT_LT((found[0]->mean - it->second.second / static_cast<double>(it->second.first)).norm(),
                1e-9);
    }
  }
}

}  // namespace
