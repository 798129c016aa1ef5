#pragma once

#include <nanoflann.hpp>

#include <cstddef>
#include <memory>
#include <vector>

#include "legofn/types.hpp"

namespace legofn {

/// 3-D KD-tree over a PointCloud (nanoflann), shared by registration, mapping and dynamic-object
/// removal. It keeps a reference to the cloud: the cloud must outlive the tree, unchanged.
/// Hides the API differences between nanoflann 1.3/1.4 (Debian 12, Ubuntu 22.04) and 1.5+.
class KdTree {
 public:
  explicit KdTree(const PointCloud& cloud, int leaf_size = 10)
      : adaptor_{&cloud},
        index_(std::make_unique<Index>(
            3, adaptor_,
            nanoflann::KDTreeSingleIndexAdaptorParams(static_cast<std::size_t>(leaf_size)))) {
    index_->buildIndex();
  }

  std::size_t size() const { return adaptor_.cloud->size(); }

  /// k nearest neighbours of q, closest first. Returns how many were found (<= k).
  std::size_t knn(const Vec3& q, std::size_t k, std::size_t* indices, double* sq_dists) const {
    if (size() == 0) return 0;
    return index_->knnSearch(q.data(), k, indices, sq_dists);
  }

  /// The nearest neighbour; false when the tree is empty.
  bool nearest(const Vec3& q, std::size_t& index, double& sq_dist) const {
    return knn(q, 1, &index, &sq_dist) == 1;
  }

  /// Every point within radius_m of q (unsorted). Fills indices and squared distances.
  std::size_t radius(const Vec3& q, double radius_m, std::vector<std::size_t>& indices,
                     std::vector<double>& sq_dists) const {
    indices.clear();
    sq_dists.clear();
    if (size() == 0) return 0;
#if NANOFLANN_VERSION >= 0x150
    std::vector<nanoflann::ResultItem<std::size_t, double>> found;
    nanoflann::SearchParameters params;
    params.sorted = false;
    index_->radiusSearch(q.data(), radius_m * radius_m, found, params);
    for (const auto& r : found) {
      indices.push_back(r.first);
      sq_dists.push_back(r.second);
    }
#else
    std::vector<std::pair<std::size_t, double>> found;
    nanoflann::SearchParams params;
    params.sorted = false;
    index_->radiusSearch(q.data(), radius_m * radius_m, found, params);
    for (const auto& r : found) {
      indices.push_back(r.first);
      sq_dists.push_back(r.second);
    }
#endif
    return indices.size();
  }

 private:
  struct Adaptor {
    const PointCloud* cloud;
    std::size_t kdtree_get_point_count() const { return cloud->size(); }
    double kdtree_get_pt(std::size_t i, std::size_t dim) const { return (*cloud)[i][dim]; }
    template <class BBox>
    bool kdtree_get_bbox(BBox&) const {
      return false;
    }
  };
  using Index = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>,
                                                    Adaptor, 3, std::size_t>;
  Adaptor adaptor_;
  std::unique_ptr<Index> index_;
};

}  // namespace legofn
