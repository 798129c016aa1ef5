#include <cstdint>
#include <vector>

#include "bindings.hpp"
#include "legofn/core/error.hpp"
#include "legofn/sim/floor.hpp"
#include "legofn/sim/raycast.hpp"

namespace legofn::bindings {
namespace {

// The floor model's arguments, in the order of every binding that takes it.
sim::Floor makeFloor(const Eigen::VectorXd& wavelength_m, const Eigen::VectorXd& angle_rad,
                     const Eigen::VectorXd& phase_rad, double relief_m, double grass_height_m,
                     double grass_cover, std::uint64_t seed) {
  return sim::Floor(
      {wavelength_m, angle_rad, phase_rad, relief_m, grass_height_m, grass_cover, seed});
}

void bind_floor(py::module_& m) {
  m.def(
      "sim_cell_uniform",
      [](const sim::RowMatX& points, double cell_m, std::uint64_t seed) {
        if (points.cols() < 1 || points.cols() > 3)
          throw InvalidInput("sim_cell_uniform: points need 1 to 3 coordinates");
        Eigen::VectorXd u(points.rows());
        for (Eigen::Index i = 0; i < points.rows(); ++i)
          u(i) =
              sim::cellUniform(points.row(i).data(), static_cast<int>(points.cols()), cell_m, seed);
        return u;
      },
      py::arg("points"), py::arg("cell_m"), py::arg("seed"),
      "Uniform number in [0, 1) per world cell of cell_m of each point (n, 1-3); seed < 2^63.");
  m.def(
      "sim_floor_height",
      [](const Eigen::VectorXd& x, const Eigen::VectorXd& y, const Eigen::VectorXd& wavelength_m,
         const Eigen::VectorXd& angle_rad, const Eigen::VectorXd& phase_rad, double relief_m,
         double grass_height_m, double grass_cover, std::uint64_t seed) {
        if (x.size() != y.size()) throw InvalidInput("sim_floor_height: x and y differ in length");
        const sim::Floor f = makeFloor(wavelength_m, angle_rad, phase_rad, relief_m, grass_height_m,
                                       grass_cover, seed);
        Eigen::VectorXd h(x.size());
        for (Eigen::Index i = 0; i < x.size(); ++i) h(i) = f.height(x(i), y(i));
        return h;
      },
      py::arg("x"), py::arg("y"), py::arg("wavelength_m"), py::arg("angle_rad"),
      py::arg("phase_rad"), py::arg("relief_m"), py::arg("grass_height_m"), py::arg("grass_cover"),
      py::arg("seed"),
      "Height of the floor (relief plus grass) above the smooth ground at world (x, y).");
  m.def(
      "sim_floor_echo",
      [](const sim::RowMat3& points, const sim::RowMat3& dirs, const Eigen::VectorXd& cos_incidence,
         const Eigen::VectorXd& range_m, const Eigen::VectorXd& wavelength_m,
         const Eigen::VectorXd& angle_rad, const Eigen::VectorXd& phase_rad, double relief_m,
         double grass_height_m, double grass_cover, std::uint64_t seed) {
        const sim::Floor f = makeFloor(wavelength_m, angle_rad, phase_rad, relief_m, grass_height_m,
                                       grass_cover, seed);
        py::gil_scoped_release release;
        return sim::floorEcho(f, points, dirs, cos_incidence, range_m);
      },
      py::arg("points"), py::arg("dirs"), py::arg("cos_incidence"), py::arg("range_m"),
      py::arg("wavelength_m"), py::arg("angle_rad"), py::arg("phase_rad"), py::arg("relief_m"),
      py::arg("grass_height_m"), py::arg("grass_cover"), py::arg("seed"),
      "Ranges of floor beams (one row each: point on the smooth ground, unit direction, cosine"
      " of incidence, range) stopped by the floor's relief and grass.");
}

}  // namespace

void bind_sim(py::module_& m) {
  bind_floor(m);
  using sim::RowMat3;
  using sim::RowMat9;
  m.def(
      "sim_cast_sweep",
      [](const py::list& sets, const sim::RowMatX& heights_m, double origin_x_m, double origin_y_m,
         double cell_m, const Eigen::VectorXd& elevation_rad, const Eigen::VectorXd& azimuth_rad,
         const RowMat3& origins, const RowMat9& rotations, double min_range_m, double max_range_m,
         bool porous_foliage, std::uint64_t seed) {
        std::vector<sim::PrimitiveSet> prims;
        for (const py::handle& h : sets) {
          const auto t = h.cast<py::tuple>();
          if (t.size() != 5)
            throw InvalidInput("primitive set: (shape, center, size, yaw, density)");
          prims.push_back({static_cast<sim::Shape>(t[0].cast<int>()), t[1].cast<RowMat3>(),
                           t[2].cast<RowMat3>(), t[3].cast<Eigen::VectorXd>(),
                           t[4].cast<Eigen::VectorXd>()});
        }
        const sim::HeightGrid ground{heights_m, origin_x_m, origin_y_m, cell_m};
        const sim::Sweep sweep{elevation_rad, azimuth_rad, origins,
                               rotations,     min_range_m, max_range_m};
        sim::CastResult r;
        {
          py::gil_scoped_release release;
          r = sim::castSweep(prims, ground, sweep, {porous_foliage, seed});
        }
        return py::make_tuple(r.range_m, r.set, r.index, r.cos_incidence, r.foliage);
      },
      py::arg("sets"), py::arg("heights_m"), py::arg("origin_x_m"), py::arg("origin_y_m"),
      py::arg("cell_m"), py::arg("elevation_rad"), py::arg("azimuth_rad"), py::arg("origins"),
      py::arg("rotations"), py::arg("min_range_m"), py::arg("max_range_m"),
      py::arg("porous_foliage"), py::arg("seed"),
      "Casts one simulated sweep; returns per-ray (range_m, set, index, cos_incidence, foliage)"
      " with set -1 = ground, -2 = nothing.");
}

}  // namespace legofn::bindings
