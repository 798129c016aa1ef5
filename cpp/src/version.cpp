#include "legofn/version.hpp"

namespace legofn {

std::string version() { return "0.1.0"; }

}  // namespace legofn
