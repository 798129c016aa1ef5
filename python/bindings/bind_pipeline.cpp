#include "bindings.hpp"

namespace legofn::bindings {

void bind_pipeline(py::module_& /*m*/) {}

}  // namespace legofn::bindings
