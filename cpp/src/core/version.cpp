#include "legofn/core/version.hpp"

namespace legofn {

std::string version() { return LEGOFN_VERSION; }

}  // namespace legofn
