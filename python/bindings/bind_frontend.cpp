// Front end (stages 1-5) for debugging and tests: projection, segmentation, features, odometry.
#include <pybind11/stl.h>

#include <optional>
#include <string>

#include "bindings.hpp"
#include "legofn/core/error.hpp"
#include "legofn/frontend/clustering.hpp"
#include "legofn/frontend/frontend.hpp"
#include "legofn/frontend/ground_segmentation.hpp"
#include "legofn/frontend/range_image.hpp"
#include "legofn/odometry/odometry.hpp"

namespace legofn::bindings {

namespace {

using IntArray = py::array_t<int, py::array::c_style | py::array::forcecast>;
using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

/// A sensor preset as a dict (legofn.sensors.SensorPreset fields): vertical angles in rad or deg.
SensorModel sensor_from_dict(const py::dict& d) {
  SensorModel s;
  if (d.contains("name")) s.name = py::str(d["name"]);
  if (d.contains("vertical_angles_rad")) {
    s.vertical_angles_rad = d["vertical_angles_rad"].cast<std::vector<double>>();
  } else if (d.contains("vertical_angles_deg")) {
    for (double a : d["vertical_angles_deg"].cast<std::vector<double>>())
      s.vertical_angles_rad.push_back(a * M_PI / 180.0);
  } else {
    throw InvalidInput("sensor: needs vertical_angles_rad or vertical_angles_deg");
  }
  if (d.contains("columns")) s.columns = d["columns"].cast<int>();
  if (d.contains("min_range_m")) s.min_range_m = d["min_range_m"].cast<double>();
  if (d.contains("max_range_m")) s.max_range_m = d["max_range_m"].cast<double>();
  if (d.contains("scan_period_s")) s.scan_period_s = d["scan_period_s"].cast<double>();
  if (d.contains("mount_height_m")) s.mount_height_m = d["mount_height_m"].cast<double>();
  return s;
}

Scan make_scan(const Eigen::Ref<const PointsArray>& points, const std::optional<IntArray>& ring,
               const std::optional<FloatArray>& time) {
  Scan scan;
  scan.points = to_cloud(points);
  if (ring) scan.ring.assign(ring->data(), ring->data() + ring->size());
  if (time) scan.time.assign(time->data(), time->data() + time->size());
  return scan;
}

Pose to_pose(const std::optional<Mat4>& m) {
  Pose T = Pose::Identity();
  if (m) T.matrix() = *m;
  return T;
}

/// Label of every input point: -2 not in the image (invalid, or lost a pixel to a closer
/// return), -1 outlier (dropped cluster), 0 ground, > 0 cluster id.
IntArray segment(const Eigen::Ref<const PointsArray>& points, const std::optional<IntArray>& ring,
                 const py::dict& sensor_dict) {
  const SensorModel sensor = sensor_from_dict(sensor_dict);
  const FrontEndConfig config;
  const Scan scan = make_scan(points, ring, std::nullopt);
  const RangeImage image = project_to_range_image(scan, sensor, config.range_image);
  std::vector<int> labels = segment_ground(image, scan.points, sensor, config.ground);
  cluster_range_image(image, sensor, config.clustering, labels);
  IntArray out(static_cast<py::ssize_t>(scan.points.size()));
  std::fill(out.mutable_data(), out.mutable_data() + out.size(), static_cast<int>(Label::kEmpty));
  for (std::size_t px = 0; px < labels.size(); ++px)
    if (image.point_index[px] >= 0) out.mutable_data()[image.point_index[px]] = labels[px];
  return out;
}

}  // namespace

void bind_frontend(py::module_& m) {
  m.def("segment", &segment, py::arg("points"), py::arg("ring") = py::none(), py::arg("sensor"),
        "Per-point labels after ground segmentation and clustering (default config): -2 not "
        "projected, -1 outlier, 0 ground, >0 cluster id.");

  py::class_<ScanFeatures>(m, "ScanFeatures")
      .def_property_readonly("edge_sharp",
                             [](const ScanFeatures& f) { return to_array(f.edge_sharp); })
      .def_property_readonly("edge_less_sharp",
                             [](const ScanFeatures& f) { return to_array(f.edge_less_sharp); })
      .def_property_readonly("planar_flat",
                             [](const ScanFeatures& f) { return to_array(f.planar_flat); })
      .def_property_readonly("planar_less_flat",
                             [](const ScanFeatures& f) { return to_array(f.planar_less_flat); })
      .def_property_readonly("ground", [](const ScanFeatures& f) { return to_array(f.ground); })
      .def_property_readonly("segmented",
                             [](const ScanFeatures& f) { return to_array(f.segmented); })
      .def_readonly("segmented_label", &ScanFeatures::segmented_label)
      .def_readonly("num_clusters", &ScanFeatures::num_clusters)
      .def_readonly("num_dropped_invalid", &ScanFeatures::num_dropped_invalid);

  py::class_<FrontEnd>(m, "FrontEnd")
      .def(py::init([](const py::dict& sensor, int min_cluster_points, bool vertical_span_exception,
                       bool deskew) {
             FrontEndConfig config;
             config.clustering.min_cluster_points = min_cluster_points;
             config.clustering.vertical_span_exception = vertical_span_exception;
             config.deskew = deskew;
             return FrontEnd(sensor_from_dict(sensor), config);
           }),
           py::arg("sensor"), py::arg("min_cluster_points") = 30,
           py::arg("vertical_span_exception") = false, py::arg("deskew") = true)
      .def(
          "process",
          [](const FrontEnd& fe, const Eigen::Ref<const PointsArray>& points,
             const std::optional<IntArray>& ring, const std::optional<FloatArray>& time,
             const std::optional<Mat4>& motion_guess) {
            const Scan scan = make_scan(points, ring, time);
            py::gil_scoped_release release;
            return fe.process(scan, to_pose(motion_guess));
          },
          py::arg("points"), py::arg("ring") = py::none(), py::arg("time") = py::none(),
          py::arg("motion_guess") = py::none(),
          "Projection, ground, clusters and features of one sweep (points N x 3, m).");

  py::class_<Odometry>(m, "Odometry")
      .def(py::init([](int max_iterations) {
             OdometryConfig config;
             config.max_iterations = max_iterations;
             return Odometry(config);
           }),
           py::arg("max_iterations") = 25)
      .def(
          "update",
          [](Odometry& odo, const ScanFeatures& f) {
            OdometryResult r;
            {
              py::gil_scoped_release release;
              r = odo.update(f);
            }
            py::dict out;
            out["T_prev_curr"] = Mat4(r.T_prev_curr.matrix());
            out["degenerate"] = r.degenerate;
            out["iterations"] = r.iterations;
            out["num_planar_correspondences"] = r.num_planar_correspondences;
            out["num_edge_correspondences"] = r.num_edge_correspondences;
            return out;
          },
          py::arg("features"), "Two-step LM against the previous scan; the first call is identity.")
      .def_property_readonly("T_odom_lidar",
                             [](const Odometry& odo) { return Mat4(odo.T_odom_lidar().matrix()); });
}

}  // namespace legofn::bindings
