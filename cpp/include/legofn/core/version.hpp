#pragma once

#include <string>

namespace legofn {

/// Library version, "major.minor.patch".
std::string version();

}  // namespace legofn
