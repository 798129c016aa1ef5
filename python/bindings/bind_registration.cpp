#include "bindings.hpp"
#include "legofn/registration/align.hpp"

namespace legofn::bindings {

namespace reg = legofn::registration;

namespace {

Pose to_pose(const Mat4& m) {
  Pose T = Pose::Identity();
  T.matrix() = m;
  return T;
}

}  // namespace

void bind_registration(py::module_& m) {
  py::class_<reg::FasterGicpOptions>(m, "FasterGicpOptions")
      .def(py::init<>())
      .def_readwrite("sigma", &reg::FasterGicpOptions::sigma)
      .def_readwrite("sigma_d", &reg::FasterGicpOptions::sigma_d)
      .def_readwrite("min_kept_fraction", &reg::FasterGicpOptions::min_kept_fraction);

  py::class_<reg::NdtOptions>(m, "NdtOptions")
      .def(py::init<>())
      .def_readwrite("resolution_m", &reg::NdtOptions::resolution_m)
      .def_readwrite("min_points_per_cell", &reg::NdtOptions::min_points_per_cell)
      .def_readwrite("outlier_ratio", &reg::NdtOptions::outlier_ratio)
      .def_readwrite("max_step_m", &reg::NdtOptions::max_step_m)
      .def_readwrite("max_line_search_steps", &reg::NdtOptions::max_line_search_steps)
      .def_readwrite("neighbor_cells", &reg::NdtOptions::neighbor_cells);

  py::class_<reg::FnOptions>(m, "FnOptions")
      .def(py::init<>())
      .def_readwrite("gicp_polish", &reg::FnOptions::gicp_polish);

  py::class_<reg::RegistrationOptions>(m, "RegistrationOptions")
      .def(py::init<>())
      .def_property(
          "T_target_source_guess",
          [](const reg::RegistrationOptions& o) { return Mat4(o.T_target_source_guess.matrix()); },
          [](reg::RegistrationOptions& o, const Mat4& T) { o.T_target_source_guess = to_pose(T); })
      .def_readwrite("downsampling_resolution_m",
                     &reg::RegistrationOptions::downsampling_resolution_m)
      .def_readwrite("max_correspondence_distance_m",
                     &reg::RegistrationOptions::max_correspondence_distance_m)
      .def_readwrite("max_iterations", &reg::RegistrationOptions::max_iterations)
      .def_readwrite("num_neighbors", &reg::RegistrationOptions::num_neighbors)
      .def_readwrite("translation_eps_m", &reg::RegistrationOptions::translation_eps_m)
      .def_readwrite("rotation_eps_rad", &reg::RegistrationOptions::rotation_eps_rad)
      .def_readwrite("num_threads", &reg::RegistrationOptions::num_threads)
      .def_readwrite("seed", &reg::RegistrationOptions::seed)
      .def_readwrite("faster_gicp", &reg::RegistrationOptions::faster_gicp)
      .def_readwrite("ndt", &reg::RegistrationOptions::ndt)
      .def_readwrite("fn", &reg::RegistrationOptions::fn);

  py::class_<reg::RegistrationResult>(m, "RegistrationResult")
      .def_property_readonly(
          "T_target_source",
          [](const reg::RegistrationResult& r) { return Mat4(r.T_target_source.matrix()); })
      .def_readonly("converged", &reg::RegistrationResult::converged)
      .def_readonly("iterations", &reg::RegistrationResult::iterations)
      .def_readonly("num_inliers", &reg::RegistrationResult::num_inliers)
      .def_readonly("fitness", &reg::RegistrationResult::fitness)
      .def_readonly("information", &reg::RegistrationResult::information);

  m.def(
      "registration_align",
      [](const Eigen::Ref<const PointsArray>& source, const Eigen::Ref<const PointsArray>& target,
         const std::string& method, const reg::RegistrationOptions& options) {
        const reg::Method parsed = reg::method_from_string(method);
        const PointCloud src = to_cloud(source);
        const PointCloud tgt = to_cloud(target);
        py::gil_scoped_release release;
        return reg::align(src, tgt, parsed, options);
      },
      py::arg("source"), py::arg("target"), py::arg("method"), py::arg("options"),
      "Registers source (N x 3) onto target (M x 3); see legofn.registration.align.");
}

}  // namespace legofn::bindings
