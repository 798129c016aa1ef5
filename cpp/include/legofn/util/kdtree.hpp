#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numeric>
#include <vector>

#include "legofn/core/types.hpp"

namespace legofn {

/// 3-D KD-tree over a PointCloud, shared by registration, mapping and dynamic-object removal.
/// Exact searches. It keeps its own copy of the points, stored leaf by leaf so that a search
/// reads contiguous memory (what makes it faster than nanoflann on registration's kNN loads),
/// so the cloud may change or go away after construction.
class KdTree {
 public:
  explicit KdTree(const PointCloud& cloud, int leaf_size = 10);

  std::size_t size() const { return index_.size(); }

  /// Cloud indices leaf by leaf: neighbouring points follow each other, so queries in this order
  /// reuse what the previous one brought into the cache.
  const std::vector<std::size_t>& leaf_order() const { return index_; }

  /// k nearest neighbours of q, closest first. Returns how many were found (<= k).
  std::size_t knn(const Vec3& q, std::size_t k, std::size_t* indices, double* sq_dists) const {
    return knn_within(q, k, std::numeric_limits<double>::infinity(), indices, sq_dists);
  }

  /// The same among the points closer than sqrt(max_sq_dist) (strictly): the bound prunes the
  /// search, so a gated query costs less than an unbounded one.
  std::size_t knn_within(const Vec3& q, std::size_t k, double max_sq_dist, std::size_t* indices,
                         double* sq_dists) const;

  /// The nearest neighbour; false when the tree is empty.
  bool nearest(const Vec3& q, std::size_t& index, double& sq_dist) const {
    return knn(q, 1, &index, &sq_dist) == 1;
  }

  /// Every point within radius_m of q (unsorted). Fills indices and squared distances.
  std::size_t radius(const Vec3& q, double radius_m, std::vector<std::size_t>& indices,
                     std::vector<double>& sq_dists) const;

 private:
  /// Inner node: children `low` and `high` split at `split` along `dim`; leaf (dim < 0): the
  /// points in slots [low, high).
  struct Node {
    double split;
    std::uint32_t low, high;
    int dim;
  };
  std::uint32_t build(const PointCloud& cloud, std::uint32_t begin, std::uint32_t end);

  std::size_t leaf_size_;
  std::vector<Node> nodes_;
  std::vector<std::size_t> index_;  // cloud index of each slot
  PointCloud points_;               // the points in slot order
};

// Implementation, inline so the searches inline into the callers' hot loops.
// A plain KD-tree (median split on the widest axis of each node's bounding box) with the
// incremental distance bound of Arya and Mount: a subtree is entered only while the squared
// distance from the query to its cell is below the current k-th distance.
namespace kdtree_detail {

/// The k best (distance, index) pairs so far, sorted; worst() prunes the search.
struct KnnResult {
  std::size_t* indices;
  double* sq_dists;
  std::size_t k;
  std::size_t count;
  double bound;
  double worst() const { return count == k ? sq_dists[k - 1] : bound; }
  void add(double d, std::size_t index) {
    std::size_t p = count < k ? count++ : k - 1;
    for (; p > 0 && sq_dists[p - 1] > d; --p) {
      sq_dists[p] = sq_dists[p - 1];
      indices[p] = indices[p - 1];
    }
    sq_dists[p] = d;
    indices[p] = index;
  }
};

struct RadiusResult {
  std::vector<std::size_t>& indices;
  std::vector<double>& sq_dists;
  double bound;
  double worst() const { return bound; }
  void add(double d, std::size_t index) {
    indices.push_back(index);
    sq_dists.push_back(d);
  }
};

}  // namespace kdtree_detail

inline KdTree::KdTree(const PointCloud& cloud, int leaf_size)
    : leaf_size_(static_cast<std::size_t>(std::max(leaf_size, 1))), index_(cloud.size()) {
  std::iota(index_.begin(), index_.end(), std::size_t{0});
  if (cloud.empty()) return;
  nodes_.reserve(4 * cloud.size() / leaf_size_ + 1);
  build(cloud, 0, static_cast<std::uint32_t>(cloud.size()));
  points_.reserve(cloud.size());
  for (std::size_t i : index_) points_.push_back(cloud[i]);
}

inline std::uint32_t KdTree::build(const PointCloud& cloud, std::uint32_t begin,
                                   std::uint32_t end) {
  const auto id = static_cast<std::uint32_t>(nodes_.size());
  nodes_.push_back({0.0, begin, end, -1});
  if (end - begin <= leaf_size_) return id;
  Vec3 lo = cloud[index_[begin]], hi = lo;
  for (std::uint32_t s = begin + 1; s < end; ++s) {
    lo = lo.cwiseMin(cloud[index_[s]]);
    hi = hi.cwiseMax(cloud[index_[s]]);
  }
  int dim = 0;
  (hi - lo).maxCoeff(&dim);
  const std::uint32_t mid = begin + (end - begin) / 2;
  std::nth_element(index_.begin() + begin, index_.begin() + mid, index_.begin() + end,
                   [&](std::size_t a, std::size_t b) { return cloud[a][dim] < cloud[b][dim]; });
  const double split = cloud[index_[mid]][dim];
  const std::uint32_t low = build(cloud, begin, mid);
  const std::uint32_t high = build(cloud, mid, end);
  nodes_[id] = {split, low, high, dim};
  return id;
}

namespace kdtree_detail {

/// Depth-first search, nearer child first. offset holds the query's distance to the current
/// cell per axis and cell_sq their sum of squares: a lower bound for every point in the cell.
template <class Result, class Nodes>
void search(const Nodes& nodes, const PointCloud& points, const std::vector<std::size_t>& index,
            std::uint32_t id, const Vec3& q, Vec3& offset, double cell_sq, Result& result) {
  const auto& node = nodes[id];
  if (node.dim < 0) {
    for (std::uint32_t s = node.low; s < node.high; ++s) {
      const double d = (points[s] - q).squaredNorm();
      if (d < result.worst()) result.add(d, index[s]);
    }
    return;
  }
  const double diff = q[node.dim] - node.split;
  const std::uint32_t near = diff < 0.0 ? node.low : node.high;
  const std::uint32_t far = diff < 0.0 ? node.high : node.low;
  search(nodes, points, index, near, q, offset, cell_sq, result);
  const double old = offset[node.dim];
  const double far_sq = cell_sq - old * old + diff * diff;
  if (far_sq < result.worst()) {
    offset[node.dim] = diff;
    search(nodes, points, index, far, q, offset, far_sq, result);
    offset[node.dim] = old;
  }
}

}  // namespace kdtree_detail

inline std::size_t KdTree::knn_within(const Vec3& q, std::size_t k, double max_sq_dist,
                                      std::size_t* indices, double* sq_dists) const {
  if (nodes_.empty() || k == 0) return 0;
  kdtree_detail::KnnResult result{indices, sq_dists, k, 0, max_sq_dist};
  Vec3 offset = Vec3::Zero();
  kdtree_detail::search(nodes_, points_, index_, 0, q, offset, 0.0, result);
  return result.count;
}

inline std::size_t KdTree::radius(const Vec3& q, double radius_m, std::vector<std::size_t>& indices,
                                  std::vector<double>& sq_dists) const {
  indices.clear();
  sq_dists.clear();
  if (nodes_.empty()) return 0;
  // Inclusive: a point exactly at radius_m counts.
  kdtree_detail::RadiusResult result{indices, sq_dists,
                                     std::nextafter(radius_m * radius_m, HUGE_VAL)};
  Vec3 offset = Vec3::Zero();
  kdtree_detail::search(nodes_, points_, index_, 0, q, offset, 0.0, result);
  return indices.size();
}

}  // namespace legofn
