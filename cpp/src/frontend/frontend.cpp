#include "legofn/frontend/frontend.hpp"

#include "legofn/core/error.hpp"
#include "legofn/frontend/deskew.hpp"

namespace legofn {

FrontEnd::FrontEnd(const SensorModel& sensor, const FrontEndConfig& config)
    : sensor_(sensor), config_(config) {
  validate_sensor_model(sensor_);
}

ScanFeatures FrontEnd::process(const Scan& scan, const Pose& motion_guess) const {
  return extract(scan, segment(scan), motion_guess);
}

SegmentedScan FrontEnd::segment(const Scan& scan) const {
  // The image is built from the raw measurement (rings and azimuths are what the sensor saw);
  // only the output positions are de-skewed.
  SegmentedScan out;
  out.image = project_to_range_image(scan, sensor_, config_.range_image);
  out.labels = segment_ground(out.image, scan.points, sensor_, config_.ground);
  out.num_clusters = cluster_range_image(out.image, sensor_, config_.clustering, out.labels);
  out.selection = select_features(out.image, out.labels, config_.features);
  return out;
}

ScanFeatures FrontEnd::extract(const Scan& scan, const SegmentedScan& segmented,
                               const Pose& motion_guess) const {
  // No motion, nothing to undo: the raw points are the de-skewed ones.
  const bool deskew_points =
      config_.deskew && !scan.time.empty() && !motion_guess.isApprox(Pose::Identity(), 1e-12);
  if (!deskew_points) return place(segmented, scan.points);
  return place(segmented, deskew(scan.points, scan.time, motion_guess, sensor_.scan_period_s));
}

ScanFeatures FrontEnd::place(const SegmentedScan& segmented, const PointCloud& points_out) const {
  if (segmented.selection.rows.size() != static_cast<std::size_t>(segmented.image.rows))
    throw InvalidInput("front end: the feature selection does not match the range image");
  ScanFeatures features = place_features(segmented.selection, points_out, config_.features);
  features.num_clusters = segmented.num_clusters;
  features.num_dropped_invalid = segmented.image.num_dropped_invalid;
  return features;
}

}  // namespace legofn
