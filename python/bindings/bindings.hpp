#pragma once

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "legofn/core/types.hpp"

namespace legofn::bindings {

namespace py = pybind11;

/// N x 3 float64 row-major array, as numpy hands them over.
using PointsArray = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

inline PointCloud to_cloud(const Eigen::Ref<const PointsArray>& a) {
  PointCloud cloud(static_cast<size_t>(a.rows()));
  for (Eigen::Index i = 0; i < a.rows(); ++i) cloud[static_cast<size_t>(i)] = a.row(i).transpose();
  return cloud;
}

inline PointsArray to_array(const PointCloud& cloud) {
  PointsArray a(static_cast<Eigen::Index>(cloud.size()), 3);
  for (size_t i = 0; i < cloud.size(); ++i)
    a.row(static_cast<Eigen::Index>(i)) = cloud[i].transpose();
  return a;
}

void bind_registration(py::module_& m);
void bind_pipeline(py::module_& m);
void bind_sim(py::module_& m);
void bind_frontend(py::module_& m);

}  // namespace legofn::bindings
