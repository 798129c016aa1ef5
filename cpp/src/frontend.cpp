#include "legofn/frontend.hpp"

#include "legofn/deskew.hpp"

namespace legofn {

FrontEnd::FrontEnd(const SensorModel& sensor, const FrontEndConfig& config)
    : sensor_(sensor), config_(config) {
  validate_sensor_model(sensor_);
}

ScanFeatures FrontEnd::process(const Scan& scan, const Pose& motion_guess) const {
  // The image is built from the raw measurement (rings and azimuths are what the sensor saw);
  // only the output positions are de-skewed.
  const RangeImage image = project_to_range_image(scan, sensor_, config_.range_image);
  std::vector<int> labels = segment_ground(image, scan.points, sensor_, config_.ground);
  const int num_clusters = cluster_range_image(image, sensor_, config_.clustering, labels);

  const bool deskew_points = config_.deskew && !scan.time.empty();
  const PointCloud deskewed =
      deskew_points ? deskew(scan.points, scan.time, motion_guess, sensor_.scan_period_s)
                    : PointCloud{};
  ScanFeatures features =
      extract_features(image, labels, deskew_points ? deskewed : scan.points, config_.features);
  features.num_clusters = num_clusters;
  features.num_dropped_invalid = image.num_dropped_invalid;
  return features;
}

}  // namespace legofn
