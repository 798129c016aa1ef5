#include "bindings.hpp"

namespace legofn::bindings {

void bind_sim(py::module_& /*m*/) {}

}  // namespace legofn::bindings
