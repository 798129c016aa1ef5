#include "bindings.hpp"

namespace legofn::bindings {

void bind_registration(py::module_& /*m*/) {}

}  // namespace legofn::bindings
