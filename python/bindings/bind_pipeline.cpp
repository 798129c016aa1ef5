#include <pybind11/stl.h>

#include "bindings.hpp"
#include "legofn/pipeline/pipeline.hpp"

namespace legofn::bindings {
namespace {

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;
using IntArray = py::array_t<int, py::array::c_style | py::array::forcecast>;

template <class T>
std::vector<T> to_vector(
    const std::optional<py::array_t<T, py::array::c_style | py::array::forcecast>>& a) {
  if (!a) return {};
  return std::vector<T>(a->data(), a->data() + a->size());
}

py::dict frame_to_dict(const FrameResult& r) {
  py::dict times;
  times["features"] = r.times.features_ms;
  times["odometry"] = r.times.odometry_ms;
  times["mapping"] = r.times.mapping_ms;
  times["loop"] = r.times.loop_ms;
  times["loop_registration"] = r.times.loop_registration_ms;
  times["pose_graph"] = r.times.pose_graph_ms;
  times["dynamic"] = r.times.dynamic_ms;
  times["free_space"] = r.times.free_space_ms;
  times["total"] = r.times.total_ms;
  py::dict d;
  d["T_world_lidar"] = Mat4(r.T_world_lidar.matrix());
  d["is_keyframe"] = r.is_keyframe;
  d["degenerate"] = r.degenerate;
  d["heading_weak"] = r.heading_weak;
  d["too_few_points"] = r.too_few_points;
  d["loop_closed"] = r.loop_closed;
  d["num_points"] = r.num_points;
  d["dynamic_points"] = r.dynamic_points;
  d["loop_candidates"] = r.loop_candidates;
  d["times_ms"] = times;
  return d;
}

py::dict loop_to_dict(const LoopEvent& e) {
  py::dict d;
  d["query"] = e.query_scan;
  d["match"] = e.match_scan;
  d["method"] = e.method;
  d["candidate"] = e.candidate;
  d["fitness"] = e.fitness;
  d["inliers"] = e.inliers;
  d["T_match_query"] = Mat4(e.T_match_query.matrix());
  d["information"] = Mat6(e.information);
  d["accepted"] = e.accepted;
  d["rule"] = to_string(e.rule);
  d["reason"] = e.reason;
  d["time_ms"] = e.time_ms;
  return d;
}

// Every config struct becomes a class with one read-write property per field; Python walks the
// properties to turn them into nested dicts (legofn.pipeline.default_config), so the defaults
// stay defined once, in C++.
#define LEGOFN_FIELD(T, f) def_readwrite(#f, &T::f)

void bind_frontend_configs(py::module_& m) {
  py::class_<RangeImageConfig>(m, "RangeImageConfig")
      .def(py::init<>())
      .LEGOFN_FIELD(RangeImageConfig, elevation_tolerance_rad);
  using G = GroundSegmentationConfig;
  py::class_<G>(m, "GroundSegmentationConfig")
      .def(py::init<>())
      .LEGOFN_FIELD(G, max_beam_elevation_rad)
      .LEGOFN_FIELD(G, max_slope_rad)
      .LEGOFN_FIELD(G, sensor_pitch_rad)
      .LEGOFN_FIELD(G, max_row_gap);
  using C = ClusteringConfig;
  py::class_<C>(m, "ClusteringConfig")
      .def(py::init<>())
      .LEGOFN_FIELD(C, angle_threshold_rad)
      .LEGOFN_FIELD(C, min_cluster_points)
      .LEGOFN_FIELD(C, vertical_span_exception)
      .LEGOFN_FIELD(C, span_min_points)
      .LEGOFN_FIELD(C, span_min_rows);
  using F = FeatureExtractionConfig;
  py::class_<F>(m, "FeatureExtractionConfig")
      .def(py::init<>())
      .LEGOFN_FIELD(F, half_window)
      .LEGOFN_FIELD(F, sectors)
      .LEGOFN_FIELD(F, max_sharp_per_sector)
      .LEGOFN_FIELD(F, max_less_sharp_per_sector)
      .LEGOFN_FIELD(F, max_flat_per_sector)
      .LEGOFN_FIELD(F, edge_threshold)
      .LEGOFN_FIELD(F, planar_threshold)
      .LEGOFN_FIELD(F, occlusion_jump_m)
      .LEGOFN_FIELD(F, max_column_gap)
      .LEGOFN_FIELD(F, max_incidence_rad)
      .LEGOFN_FIELD(F, ground_column_stride)
      .LEGOFN_FIELD(F, less_flat_voxel_m)
      .LEGOFN_FIELD(F, min_cut_surface_m);
  py::class_<FrontEndConfig>(m, "FrontEndConfig")
      .def(py::init<>())
      .LEGOFN_FIELD(FrontEndConfig, range_image)
      .LEGOFN_FIELD(FrontEndConfig, ground)
      .LEGOFN_FIELD(FrontEndConfig, clustering)
      .LEGOFN_FIELD(FrontEndConfig, features)
      .LEGOFN_FIELD(FrontEndConfig, deskew);
  using O = OdometryConfig;
  py::class_<O>(m, "OdometryConfig")
      .def(py::init<>())
      .LEGOFN_FIELD(O, max_iterations)
      .LEGOFN_FIELD(O, reassociate_every)
      .LEGOFN_FIELD(O, max_correspondence_distance_m)
      .LEGOFN_FIELD(O, max_row_gap)
      .LEGOFN_FIELD(O, max_ground_tilt_rad)
      .LEGOFN_FIELD(O, huber_threshold_m)
      .LEGOFN_FIELD(O, degeneracy_eigenvalue_min)
      .LEGOFN_FIELD(O, edge_degeneracy_eigenvalue_min)
      .LEGOFN_FIELD(O, convergence_rotation_rad)
      .LEGOFN_FIELD(O, convergence_translation_m)
      .LEGOFN_FIELD(O, max_rounds)
      .LEGOFN_FIELD(O, round_translation_m)
      .LEGOFN_FIELD(O, round_rotation_rad)
      .LEGOFN_FIELD(O, constant_velocity_prior);
}

// Enum values are named as in YAML (legofn.config reads and writes the names).
void bind_config_enums(py::module_& m) {
  py::enum_<LoopMethod>(m, "LoopMethod")
      .value("none", LoopMethod::kNone)
      .value("icp", LoopMethod::kIcp)
      .value("plane_icp", LoopMethod::kPlaneIcp)
      .value("gicp", LoopMethod::kGicp)
      .value("faster_gicp", LoopMethod::kFasterGicp)
      .value("ndt", LoopMethod::kNdt)
      .value("fn", LoopMethod::kFn);
  py::enum_<LoopCandidates>(m, "LoopCandidates")
      .value("distance", LoopCandidates::kDistance)
      .value("descriptor", LoopCandidates::kDescriptor)
      .value("both", LoopCandidates::kBoth);
  py::enum_<RobustLoss>(m, "RobustLoss")
      .value("gnc", RobustLoss::kGnc)
      .value("cauchy", RobustLoss::kCauchy)
      .value("huber", RobustLoss::kHuber)
      .value("none", RobustLoss::kNone);
}

void bind_backend_configs(py::module_& m) {
  using K = KeyframeConfig;
  py::class_<K>(m, "KeyframeConfig")
      .def(py::init<>())
      .LEGOFN_FIELD(K, distance_m)
      .LEGOFN_FIELD(K, angle_rad)
      .LEGOFN_FIELD(K, edge_voxel_m)
      .LEGOFN_FIELD(K, surf_voxel_m)
      .LEGOFN_FIELD(K, loop_voxel_m)
      .LEGOFN_FIELD(K, scan_max_edge_points)
      .LEGOFN_FIELD(K, scan_max_surf_points);
  using M = MappingConfig;
  py::class_<M>(m, "MappingConfig")
      .def(py::init<>())
      .LEGOFN_FIELD(M, keyframes)
      .LEGOFN_FIELD(M, submap_keyframes)
      .LEGOFN_FIELD(M, max_iterations)
      .LEGOFN_FIELD(M, num_neighbors)
      .LEGOFN_FIELD(M, max_neighbor_distance_m)
      .LEGOFN_FIELD(M, max_plane_residual_m)
      .LEGOFN_FIELD(M, edge_linearity)
      .LEGOFN_FIELD(M, huber_delta_m)
      .LEGOFN_FIELD(M, edge_weight)
      .LEGOFN_FIELD(M, degeneracy_eigenvalue)
      .LEGOFN_FIELD(M, prior_eigenvalue)
      .LEGOFN_FIELD(M, turn_rate_decay_s)
      .LEGOFN_FIELD(M, lm_damping)
      .LEGOFN_FIELD(M, convergence_translation_m)
      .LEGOFN_FIELD(M, convergence_rotation_rad)
      .LEGOFN_FIELD(M, reuse_translation_m)
      .LEGOFN_FIELD(M, reuse_rotation_rad)
      .LEGOFN_FIELD(M, min_correspondences);
  using SC = ScanContextConfig;
  py::class_<SC>(m, "ScanContextConfig")
      .def(py::init<>())
      .LEGOFN_FIELD(SC, rings)
      .LEGOFN_FIELD(SC, sectors)
      .LEGOFN_FIELD(SC, max_radius_m)
      .LEGOFN_FIELD(SC, lidar_height_m)
      .LEGOFN_FIELD(SC, ring_key_candidates)
      .LEGOFN_FIELD(SC, search_ratio);
  using L = LoopConfig;
  py::class_<L>(m, "LoopConfig")
      .def(py::init<>())
      .LEGOFN_FIELD(L, method)
      .LEGOFN_FIELD(L, candidates)
      .LEGOFN_FIELD(L, scan_context)
      .LEGOFN_FIELD(L, descriptor_max_distance)
      .LEGOFN_FIELD(L, search_radius_m)
      .LEGOFN_FIELD(L, time_gap_s)
      .LEGOFN_FIELD(L, min_interval_s)
      .LEGOFN_FIELD(L, target_half_window)
      .LEGOFN_FIELD(L, target_voxel_m)
      .LEGOFN_FIELD(L, fitness_gate_m2)
      .LEGOFN_FIELD(L, min_inlier_ratio)
      .LEGOFN_FIELD(L, overlap_distance_m)
      .LEGOFN_FIELD(L, min_overlap_ratio)
      .LEGOFN_FIELD(L, max_loop_distance_m)
      .LEGOFN_FIELD(L, max_correspondence_distance_m)
      .LEGOFN_FIELD(L, max_iterations)
      .LEGOFN_FIELD(L, fn_gicp_polish)
      .LEGOFN_FIELD(L, use_registration_information)
      .LEGOFN_FIELD(L, information_min_sigma_translation_m)
      .LEGOFN_FIELD(L, information_min_sigma_rotation_rad)
      .LEGOFN_FIELD(L, agreement_allowance_m)
      .LEGOFN_FIELD(L, agreement_drift_ratio)
      .LEGOFN_FIELD(L, agreement_weak_drift_ratio)
      .LEGOFN_FIELD(L, heading_allowance_rad)
      .LEGOFN_FIELD(L, heading_drift_rad_per_m)
      .LEGOFN_FIELD(L, heading_pivot_radius_m)
      .LEGOFN_FIELD(L, max_guess_correction_m)
      .LEGOFN_FIELD(L, uniqueness_shift_m)
      .LEGOFN_FIELD(L, uniqueness_distinct_m)
      .LEGOFN_FIELD(L, uniqueness_overlap_ratio)
      .LEGOFN_FIELD(L, uniqueness_wrong_basin_ratio);
  using D = DynamicRemovalConfig;
  py::class_<D>(m, "DynamicRemovalConfig")
      .def(py::init<>())
      .LEGOFN_FIELD(D, enabled)
      .LEGOFN_FIELD(D, support_radius_m)
      .LEGOFN_FIELD(D, max_support_ratio)
      .LEGOFN_FIELD(D, see_through_margin_m)
      .LEGOFN_FIELD(D, min_free_ratio)
      .LEGOFN_FIELD(D, free_space_keyframes)
      .LEGOFN_FIELD(D, no_return_window_columns)
      .LEGOFN_FIELD(D, no_return_max_range_m)
      .LEGOFN_FIELD(D, min_cluster_points)
      .LEGOFN_FIELD(D, submap_keyframes)
      .LEGOFN_FIELD(D, feature_radius_m)
      .LEGOFN_FIELD(D, free_space_voxels)
      .LEGOFN_FIELD(D, free_space_voxel_m)
      .LEGOFN_FIELD(D, free_space_hit_margin_m)
      .LEGOFN_FIELD(D, free_space_hit_inflation_voxels)
      .LEGOFN_FIELD(D, free_space_max_range_m)
      .LEGOFN_FIELD(D, free_space_neighbours)
      .LEGOFN_FIELD(D, free_space_ray_voxel_m)
      .LEGOFN_FIELD(D, no_return_ray_m)
      .LEGOFN_FIELD(D, free_space_window_keyframes)
      .LEGOFN_FIELD(D, strong_free_ratio)
      .LEGOFN_FIELD(D, final_pass)
      .LEGOFN_FIELD(D, final_min_free_ratio)
      .LEGOFN_FIELD(D, final_min_passed_per_hit)
      .LEGOFN_FIELD(D, final_radius_m)
      .LEGOFN_FIELD(D, final_max_points)
      .LEGOFN_FIELD(D, final_scan_stride);
  using P = PoseGraphConfig;
  py::class_<P>(m, "PoseGraphConfig")
      .def(py::init<>())
      .LEGOFN_FIELD(P, robust_loss)
      .LEGOFN_FIELD(P, robust_scale)
      .LEGOFN_FIELD(P, gnc_step)
      .LEGOFN_FIELD(P, odometry_sigma_translation_m)
      .LEGOFN_FIELD(P, odometry_sigma_rotation_rad)
      .LEGOFN_FIELD(P, released_heading_sigma_rad)
      .LEGOFN_FIELD(P, max_iterations);
  using PC = PipelineConfig;
  py::class_<PC>(m, "PipelineConfig")
      .def(py::init<>())
      .LEGOFN_FIELD(PC, frontend)
      .LEGOFN_FIELD(PC, odometry)
      .LEGOFN_FIELD(PC, mapping)
      .LEGOFN_FIELD(PC, loop)
      .LEGOFN_FIELD(PC, pose_graph)
      .LEGOFN_FIELD(PC, dynamic_removal)
      .LEGOFN_FIELD(PC, map_voxel_m)
      .LEGOFN_FIELD(PC, min_feature_points);
}

#undef LEGOFN_FIELD

}  // namespace

void bind_pipeline(py::module_& m) {
  bind_config_enums(m);
  bind_frontend_configs(m);
  bind_backend_configs(m);
  py::class_<Pipeline>(m, "Pipeline")
      .def(py::init([](const PipelineConfig& config, const std::string& name,
                       const std::vector<double>& vertical_angles_rad, int columns,
                       double min_range_m, double max_range_m, double scan_period_s) {
             SensorModel sensor;
             sensor.name = name;
             sensor.vertical_angles_rad = vertical_angles_rad;
             sensor.columns = columns;
             sensor.min_range_m = min_range_m;
             sensor.max_range_m = max_range_m;
             sensor.scan_period_s = scan_period_s;
             return std::make_unique<Pipeline>(sensor, config);
           }),
           py::arg("config"), py::arg("name"), py::arg("vertical_angles_rad"), py::arg("columns"),
           py::arg("min_range_m"), py::arg("max_range_m"), py::arg("scan_period_s"))
      .def(
          "process",
          [](Pipeline& self, const Eigen::Ref<const PointsArray>& points, double timestamp,
             const std::optional<FloatArray>& intensity, const std::optional<IntArray>& ring,
             const std::optional<FloatArray>& time) {
            Scan scan;
            scan.points = to_cloud(points);
            scan.timestamp = timestamp;
            scan.intensity = to_vector(intensity);
            scan.ring = to_vector(ring);
            scan.time = to_vector(time);
            FrameResult r;
            {
              py::gil_scoped_release release;
              r = self.process(scan);
            }
            return frame_to_dict(r);
          },
          py::arg("points"), py::arg("timestamp"), py::arg("intensity") = py::none(),
          py::arg("ring") = py::none(), py::arg("time") = py::none())
      .def("trajectory",
           [](const Pipeline& self) {
             const auto poses = self.trajectory();
             py::array_t<double> out(
                 {static_cast<py::ssize_t>(poses.size()), py::ssize_t{4}, py::ssize_t{4}});
             auto a = out.mutable_unchecked<3>();
             for (size_t i = 0; i < poses.size(); ++i)
               for (int r = 0; r < 4; ++r)
                 for (int c = 0; c < 4; ++c)
                   a(static_cast<py::ssize_t>(i), r, c) = poses[i].matrix()(r, c);
             return out;
           })
      .def("map", [](const Pipeline& self) { return to_array(self.map()); })
      .def("finish", &Pipeline::finish, py::call_guard<py::gil_scoped_release>())
      .def("num_keyframes", [](const Pipeline& self) { return self.keyframes().size(); })
      .def("keyframe_scans",
           [](const Pipeline& self) {
             std::vector<int> out;
             for (const Keyframe& kf : self.keyframes()) out.push_back(kf.scan_index);
             return out;
           })
      .def("total_dynamic_points", &Pipeline::total_dynamic_points)
      .def("removed_dynamic_points",
           [](const Pipeline& self) {
             py::list out;
             for (const RemovedPoints& r : self.removed_dynamic_points())
               out.append(py::make_tuple(r.scan_index, to_array(r.points_lidar)));
             return out;
           })
      .def("loop_events", [](const Pipeline& self) {
        py::list out;
        for (const LoopEvent& e : self.loop_events()) out.append(loop_to_dict(e));
        return out;
      });
}

}  // namespace legofn::bindings
