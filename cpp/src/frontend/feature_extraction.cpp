#include "legofn/frontend/feature_extraction.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "legofn/core/error.hpp"
#include "legofn/util/voxel_grid.hpp"

namespace legofn {

namespace {

/// One segmented pixel of a row, in column order.
struct RowPoint {
  int col;
  float range_m;
  int point;
  int label;
  /// The surface goes on into returns that segmentation dropped (on the left / right column):
  /// the end of the row segment there is not a real silhouette.
  bool continues_left = false, continues_right = false;
};

/// Picks features in one row, following LeGO-LOAM's featureAssociation.
class RowExtractor {
 public:
  RowExtractor(const FeatureExtractionConfig& config, int cols)
      : cfg_(config),
        tan_incidence_(std::tan(config.max_incidence_rad)),
        column_rad_(2.0 * M_PI / cols) {}

  void run(const std::vector<RowPoint>& row, RowSelection& out) {
    const int k = cfg_.half_window;
    const int n = static_cast<int>(row.size());
    if (n < 2 * k + 1) return;
    compute_curvature(row);
    mark_unreliable(row);
    for (int s = 0; s < cfg_.sectors; ++s) {
      const int begin = k + (n - 2 * k) * s / cfg_.sectors;
      const int end = k + (n - 2 * k) * (s + 1) / cfg_.sectors;  // exclusive
      if (end <= begin) continue;
      order_.resize(static_cast<std::size_t>(end - begin));
      std::iota(order_.begin(), order_.end(), begin);
      std::sort(order_.begin(), order_.end(), [&](int a, int b) { return curv(a) < curv(b); });
      pick_edges(row, out);
      pick_flats(row, out);
      for (int i = begin; i < end; ++i)
        if (!edge_[static_cast<std::size_t>(i)] && !veil_[static_cast<std::size_t>(i)])
          out.less_flat.push_back(point(row, i));
    }
  }

 private:
  double curv(int i) const { return curvature_[static_cast<std::size_t>(i)]; }
  static int point(const std::vector<RowPoint>& row, int i) {
    return row[static_cast<std::size_t>(i)].point;
  }

  // LOAM eq. (1) on ranges, as LeGO-LOAM: c_i = (sum_{j in S} r_j - |S| r_i)^2.
  void compute_curvature(const std::vector<RowPoint>& row) {
    const int k = cfg_.half_window, n = static_cast<int>(row.size());
    curvature_.assign(row.size(), 0.0);
    picked_.assign(row.size(), 0);
    edge_.assign(row.size(), 0);
    veil_.assign(row.size(), 0);
    for (int i = 0; i < n; ++i) {
      if (i < k || i >= n - k) {
        picked_[static_cast<std::size_t>(i)] = 1;
        continue;
      }
      double diff = -2.0 * k * row[static_cast<std::size_t>(i)].range_m;
      for (int j = i - k; j <= i + k; ++j)
        if (j != i) diff += row[static_cast<std::size_t>(j)].range_m;
      curvature_[static_cast<std::size_t>(i)] = diff * diff;
    }
  }

  // Occluded and parallel-beam points (LOAM Fig. 4): their neighbourhood changes with the
  // viewpoint, so they are never features. Nor are points whose window reaches across a
  // surface that segmentation cut off (its range jump is an artefact of the cut).
  void mark_unreliable(const std::vector<RowPoint>& row) {
    const int k = cfg_.half_window, n = static_cast<int>(row.size());
    auto mark = [&](int from, int to) {
      for (int j = std::max(from, 0); j <= std::min(to, n - 1); ++j)
        picked_[static_cast<std::size_t>(j)] = 1;
    };
    for (int i = 0; i < n; ++i) {
      if (row[static_cast<std::size_t>(i)].continues_right) mark(i - k, i);
      if (row[static_cast<std::size_t>(i)].continues_left) mark(i, i + k);
    }
    for (int i = k; i < n - k; ++i) {
      const auto& a = row[static_cast<std::size_t>(i)];
      const auto& b = row[static_cast<std::size_t>(i + 1)];
      if (b.col - a.col < cfg_.max_column_gap) {
        if (a.range_m - b.range_m > cfg_.occlusion_jump_m) mark(i - k, i);
        if (b.range_m - a.range_m > cfg_.occlusion_jump_m) mark(i + 1, i + 1 + k);
      }
      // On a plane at incidence phi the range changes by r tan(phi) per radian of azimuth.
      const auto& before = row[static_cast<std::size_t>(i - 1)];
      const double per_col = tan_incidence_ * column_rad_ * a.range_m;
      if (std::abs(before.range_m - a.range_m) > per_col * (a.col - before.col) &&
          std::abs(b.range_m - a.range_m) > per_col * (b.col - a.col)) {
        picked_[static_cast<std::size_t>(i)] = 1;
        veil_[static_cast<std::size_t>(i)] = 1;
      }
    }
  }

  // A chosen feature suppresses its close neighbours so features spread out.
  void suppress_neighbours(const std::vector<RowPoint>& row, int i) {
    const int k = cfg_.half_window, n = static_cast<int>(row.size());
    picked_[static_cast<std::size_t>(i)] = 1;
    for (int dir : {1, -1}) {
      for (int l = 1; l <= k; ++l) {
        const int j = i + dir * l, prev = j - dir;
        if (j < 0 || j >= n) break;
        if (std::abs(row[static_cast<std::size_t>(j)].col -
                     row[static_cast<std::size_t>(prev)].col) > cfg_.max_column_gap)
          break;
        picked_[static_cast<std::size_t>(j)] = 1;
      }
    }
  }

  void pick_edges(const std::vector<RowPoint>& row, RowSelection& out) {
    int count = 0;
    for (auto it = order_.rbegin(); it != order_.rend(); ++it) {
      const int i = *it;
      if (curv(i) <= cfg_.edge_threshold) break;
      if (picked_[static_cast<std::size_t>(i)] ||
          row[static_cast<std::size_t>(i)].label == static_cast<int>(Label::kGround))
        continue;
      if (++count > cfg_.max_less_sharp_per_sector) break;
      if (count <= cfg_.max_sharp_per_sector) out.edge_sharp.push_back(point(row, i));
      out.edge_less_sharp.push_back(point(row, i));
      edge_[static_cast<std::size_t>(i)] = 1;
      suppress_neighbours(row, i);
    }
  }

  // Planar query points come from the ground only (LeGO-LOAM): they drive the first LM step.
  void pick_flats(const std::vector<RowPoint>& row, RowSelection& out) {
    int count = 0;
    for (const int i : order_) {
      if (curv(i) >= cfg_.planar_threshold || count >= cfg_.max_flat_per_sector) break;
      if (picked_[static_cast<std::size_t>(i)] ||
          row[static_cast<std::size_t>(i)].label != static_cast<int>(Label::kGround))
        continue;
      ++count;
      out.planar_flat.push_back(point(row, i));
      suppress_neighbours(row, i);
    }
  }

  const FeatureExtractionConfig& cfg_;
  const double tan_incidence_, column_rad_;
  std::vector<double> curvature_;
  std::vector<char> picked_, edge_, veil_;
  std::vector<int> order_;
};

/// The selection of one range-image row.
RowSelection select_row(const RangeImage& image, const std::vector<int>& labels, int r,
                        const FeatureExtractionConfig& config, RowExtractor& extractor,
                        std::vector<RowPoint>& row) {
  RowSelection out;
  row.clear();
  const int ground = static_cast<int>(Label::kGround);
  const int stride = std::max(config.ground_column_stride, 1);
  const double column_rad = 2.0 * M_PI / image.cols;
  for (int c = 0; c < image.cols; ++c) {
    const auto px = static_cast<std::size_t>(image.pixel(r, c));
    const int label = labels[px];
    if (label < ground) continue;  // empty or outlier
    const int point = image.point_index[px];
    if (label == ground) {
      out.ground.push_back(point);
      if (c % stride != 0) continue;
    }
    RowPoint rp{c, image.range_m[px], point, label};
    // Walk into the dropped returns beside the point while the surface stays smooth; a cut
    // through a wide surface (a wall seen at a grazing angle) is an artefact, the cut through
    // the flank of a trunk is close enough to its silhouette.
    auto continues = [&](int step) {
      float last = rp.range_m;
      double width_m = 0.0;
      for (int k = 1; k <= image.cols / 4; ++k) {
        const auto npx = static_cast<std::size_t>(
            image.pixel(r, ((c + step * k) % image.cols + image.cols) % image.cols));
        if (labels[npx] != static_cast<int>(Label::kOutlier) ||
            std::abs(image.range_m[npx] - last) >= config.occlusion_jump_m)
          return false;
        last = image.range_m[npx];
        width_m += last * column_rad;
        if (width_m >= config.min_cut_surface_m) return true;
      }
      return false;
    };
    rp.continues_left = continues(-1);
    rp.continues_right = continues(+1);
    row.push_back(rp);
    out.segmented.push_back(point);
    out.segmented_label.push_back(label);
  }
  extractor.run(row, out);
  return out;
}

template <class T>
void append(std::vector<T>& to, const std::vector<T>& from) {
  to.insert(to.end(), from.begin(), from.end());
}

}  // namespace

FeatureSelection select_features(const RangeImage& image, const std::vector<int>& labels,
                                 const FeatureExtractionConfig& config) {
  if (labels.size() != image.point_index.size())
    throw InvalidInput("feature extraction: labels do not match the range image");
  FeatureSelection out;
  out.rows.resize(static_cast<std::size_t>(std::max(image.rows, 0)));
  // Rows are independent (LOAM's curvature runs along a beam), so they run in parallel; each
  // keeps its own output and order, whatever the thread count.
#pragma omp parallel
  {
    RowExtractor extractor(config, image.cols);
    std::vector<RowPoint> row;
#pragma omp for schedule(dynamic)
    for (int r = 0; r < image.rows; ++r)
      out.rows[static_cast<std::size_t>(r)] = select_row(image, labels, r, config, extractor, row);
  }
  return out;
}

ScanFeatures place_features(const FeatureSelection& selection, const PointCloud& points_out,
                            const FeatureExtractionConfig& config) {
  ScanFeatures out;
  const auto gather = [&](const std::vector<int>& indices, PointCloud& to) {
    for (const int i : indices) {
      if (i < 0 || static_cast<std::size_t>(i) >= points_out.size())
        throw InvalidInput("feature placement: the selection is of another scan");
      to.push_back(points_out[static_cast<std::size_t>(i)]);
    }
  };
  // The per-row downsampling of the less-flat points is most of the placement; rows are
  // independent and keep their order.
  const auto rows = static_cast<std::ptrdiff_t>(selection.rows.size());
  std::vector<PointCloud> less_flat(selection.rows.size());
  bool out_of_range = false;  // an exception cannot leave a parallel region
#pragma omp parallel for schedule(dynamic) reduction(|| : out_of_range)
  for (std::ptrdiff_t r = 0; r < rows; ++r) {
    PointCloud row_points;
    for (const int i : selection.rows[static_cast<std::size_t>(r)].less_flat) {
      if (i < 0 || static_cast<std::size_t>(i) >= points_out.size()) {
        out_of_range = true;
        break;
      }
      row_points.push_back(points_out[static_cast<std::size_t>(i)]);
    }
    less_flat[static_cast<std::size_t>(r)] = voxel_downsample(row_points, config.less_flat_voxel_m);
  }
  if (out_of_range) throw InvalidInput("feature placement: the selection is of another scan");
  for (std::size_t r = 0; r < selection.rows.size(); ++r) {
    const RowSelection& row = selection.rows[r];
    gather(row.edge_sharp, out.edge_sharp);
    gather(row.edge_less_sharp, out.edge_less_sharp);
    out.edge_less_sharp_row.insert(out.edge_less_sharp_row.end(), row.edge_less_sharp.size(),
                                   static_cast<int>(r));
    gather(row.planar_flat, out.planar_flat);
    append(out.planar_less_flat, less_flat[r]);
    out.planar_less_flat_row.resize(out.planar_less_flat.size(), static_cast<int>(r));
    gather(row.ground, out.ground);
    gather(row.segmented, out.segmented);
    append(out.segmented_label, row.segmented_label);
  }
  return out;
}

ScanFeatures extract_features(const RangeImage& image, const std::vector<int>& labels,
                              const PointCloud& points_out, const FeatureExtractionConfig& config) {
  return place_features(select_features(image, labels, config), points_out, config);
}

}  // namespace legofn
