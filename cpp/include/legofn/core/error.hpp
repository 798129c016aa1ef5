#pragma once

#include <stdexcept>
#include <string>

namespace legofn {

/// Base of every exception the core throws; the bindings turn it into a Python ValueError.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The caller passed data the algorithm cannot work with (empty cloud, bad size, NaN pose).
class InvalidInput : public Error {
 public:
  using Error::Error;
};

}  // namespace legofn
