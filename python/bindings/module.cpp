// legofn._core: thin pybind11 bindings over the C++ core. No logic lives here: each bind_*.cpp
// converts numpy arrays to core types, calls the core and converts the result back.
#include <pybind11/pybind11.h>

#include "bindings.hpp"
#include "legofn/core/error.hpp"
#include "legofn/core/version.hpp"

namespace py = pybind11;

PYBIND11_MODULE(_core, m) {
  m.doc() = "LeGO-LOAM-FN C++ core";
  m.def("version", &legofn::version);
  // Core exceptions become ValueError so the CLI can print one line without a C++ trace.
  py::register_exception<legofn::Error>(m, "CoreError", PyExc_ValueError);
  legofn::bindings::bind_registration(m);
  legofn::bindings::bind_pipeline(m);
  legofn::bindings::bind_sim(m);
  legofn::bindings::bind_frontend(m);
}
