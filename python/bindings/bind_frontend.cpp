#include "bindings.hpp"

namespace legofn::bindings {

void bind_frontend(py::module_& /*m*/) {}

}  // namespace legofn::bindings
