#pragma once
// Internal: the loop closer's reasons (loops.csv) are printf-formatted numbers.
#include <cstdio>
#include <string>

namespace legofn::detail {

/// fmt with up to two doubles (a format using one ignores b).
inline std::string format(const char* fmt, double a, double b = 0.0) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), fmt, a, b);
  return buf;
}

}  // namespace legofn::detail
