#include <string>

#include "legofn/core/error.hpp"
#include "legofn/loop/closer.hpp"

namespace legofn {

std::optional<registration::Method> registration_method(LoopMethod method) {
  using registration::Method;
  switch (method) {
    case LoopMethod::kNone:
      return std::nullopt;
    case LoopMethod::kIcp:
      return Method::kIcp;
    case LoopMethod::kPlaneIcp:
      return Method::kPlaneIcp;
    case LoopMethod::kGicp:
      return Method::kGicp;
    case LoopMethod::kFasterGicp:
      return Method::kFasterGicp;
    case LoopMethod::kNdt:
      return Method::kNdt;
    case LoopMethod::kFn:
      return Method::kFn;
  }
  throw InvalidInput("loop closure: unknown loop method");
}

std::string to_string(LoopMethod method) {
  const auto m = registration_method(method);
  return m ? registration::to_string(*m) : "none";
}

std::string to_string(LoopCandidates candidates) {
  switch (candidates) {
    case LoopCandidates::kDistance:
      return "distance";
    case LoopCandidates::kDescriptor:
      return "descriptor";
    case LoopCandidates::kBoth:
      return "both";
  }
  return "unknown";
}

}  // namespace legofn
