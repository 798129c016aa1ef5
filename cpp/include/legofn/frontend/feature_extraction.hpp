#pragma once

#include <vector>

#include "legofn/frontend/features.hpp"
#include "legofn/frontend/range_image.hpp"

namespace legofn {

/// LeGO-LOAM feature extraction (LOAM's curvature rule on the segmented range image).
struct FeatureExtractionConfig {
  int half_window = 5;  ///< curvature from this many neighbours on each side along the row
  int sectors = 6;      ///< each row is split so features spread around the sensor
  int max_sharp_per_sector = 2;
  int max_less_sharp_per_sector = 20;
  int max_flat_per_sector = 4;
  /// Curvature c = (sum of the 2k neighbour ranges - 2k r_i)^2 in m^2 (LeGO-LOAM: 0.1 both).
  double edge_threshold = 0.1;
  double planar_threshold = 0.1;
  /// Occlusion: a range jump larger than this between neighbours less than max_column_gap apart
  /// makes the far side's points unreliable (they can be occluded after moving).
  double occlusion_jump_m = 0.3;
  int max_column_gap = 10;
  /// A row segment that ends where segmentation dropped at least this much more of the same
  /// smooth surface (a wall at a grazing angle split by the clustering angle) has no real edge
  /// there; its end points are not features.
  double min_cut_surface_m = 0.3;
  /// Parallel beam: a point whose range differs from both neighbours as much as on a surface
  /// seen at more than this incidence lies on a surface nearly parallel to the beam (LOAM Fig.
  /// 4a). LeGO-LOAM's fixed 2 % of the range is ~80 deg at 0.2 deg per column; curvature on such
  /// a surface is large although it is smooth, so a corridor wall would yield false edges.
  double max_incidence_rad = 1.2217;  // 70 deg
  /// Ground enters the feature rows on every n-th column only (LeGO-LOAM: 5), so the odometry is
  /// not swamped by ground points; ScanFeatures::ground keeps all of them.
  int ground_column_stride = 5;
  double less_flat_voxel_m = 0.2;  ///< per-row downsampling of the less-flat points
};

/// The features of one range-image row as indices into Scan::points.
struct RowSelection {
  std::vector<int> edge_sharp, edge_less_sharp, planar_flat;
  std::vector<int> less_flat;  ///< before the per-row voxel downsampling
  std::vector<int> ground, segmented, segmented_label;
};

/// Which returns are features. It depends on the ranges and labels only, not on the output
/// positions, so a sweep is selected once and placed again after de-skewing.
struct FeatureSelection {
  std::vector<RowSelection> rows;  ///< one per range-image row
};

/// The selection step of extract_features. Throws InvalidInput when labels do not match image.
FeatureSelection select_features(const RangeImage& image, const std::vector<int>& labels,
                                 const FeatureExtractionConfig& config);

/// The placement step: ScanFeatures at the positions points_out (indexed like Scan::points).
ScanFeatures place_features(const FeatureSelection& selection, const PointCloud& points_out,
                            const FeatureExtractionConfig& config);

/// Edge and planar features from a labelled range image (labels from segment_ground and
/// cluster_range_image). points_out gives each pixel's output position (de-skewed or raw),
/// indexed like Scan::points. Fills every field of ScanFeatures except the counters.
ScanFeatures extract_features(const RangeImage& image, const std::vector<int>& labels,
                              const PointCloud& points_out, const FeatureExtractionConfig& config);

}  // namespace legofn
