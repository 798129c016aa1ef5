#pragma once

#include "legofn/core/sensor.hpp"
#include "legofn/core/types.hpp"
#include "legofn/frontend/clustering.hpp"
#include "legofn/frontend/feature_extraction.hpp"
#include "legofn/frontend/features.hpp"
#include "legofn/frontend/ground_segmentation.hpp"
#include "legofn/frontend/range_image.hpp"

namespace legofn {

struct FrontEndConfig {
  RangeImageConfig range_image;
  GroundSegmentationConfig ground;
  ClusteringConfig clustering;  ///< min_cluster_points = 30 (paper step 1)
  FeatureExtractionConfig features;
  bool deskew = true;  ///< uses Scan::time when present
};

/// Stages 1-3 of one sweep and the choice of its features (paper step 1): everything that
/// depends on the raw measurement only, not on where de-skewing puts the points.
struct SegmentedScan {
  RangeImage image;
  std::vector<int> labels;  ///< per pixel (see Label), cluster ids >= 1
  int num_clusters = 0;
  FeatureSelection selection;
};

/// Stages 1-4 of one sweep: projection, ground, clusters, features (paper step 1).
class FrontEnd {
 public:
  /// Throws InvalidInput when the sensor model cannot build a range image.
  FrontEnd(const SensorModel& sensor, const FrontEndConfig& config);

  /// motion_guess = expected T_prev_curr over one sweep, used to de-skew points by their
  /// per-point time (ignored when the scan has no time field). The output is in the sensor frame
  /// at the sweep start (Scan::timestamp).
  ScanFeatures process(const Scan& scan, const Pose& motion_guess = Pose::Identity()) const;

  /// Stages 1-3 and the feature choice. They depend on the raw measurement only, so one
  /// segmentation serves every de-skewing: process(scan, m) == extract(scan, segment(scan), m).
  SegmentedScan segment(const Scan& scan) const;

  /// The features of a segmentation of this scan, the points de-skewed by motion_guess.
  ScanFeatures extract(const Scan& scan, const SegmentedScan& segmented,
                       const Pose& motion_guess = Pose::Identity()) const;

  /// The features of a segmentation of this scan at points_out: the scan's points, in its order,
  /// as they should be output (e.g. de-skewed once for several uses).
  ScanFeatures place(const SegmentedScan& segmented, const PointCloud& points_out) const;

  const SensorModel& sensor() const { return sensor_; }
  const FrontEndConfig& config() const { return config_; }

 private:
  SensorModel sensor_;
  FrontEndConfig config_;
};

}  // namespace legofn
