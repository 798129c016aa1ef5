#include <cstdint>
#include <vector>

#include "bindings.hpp"
#include "legofn/core/error.hpp"
#include "legofn/sim/raycast.hpp"

namespace legofn::bindings {

void bind_sim(py::module_& m) {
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
