#pragma once
// Internal: per-stage wall times for StageTimes.
#include <chrono>

namespace legofn::detail {

/// Adds the wall time of its scope to a stage's total, in milliseconds.
class ScopedTimer {
 public:
  explicit ScopedTimer(double& total_ms) : total_ms_(total_ms), start_(Clock::now()) {}
  ~ScopedTimer() {
    total_ms_ += std::chrono::duration<double, std::milli>(Clock::now() - start_).count();
  }
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;

 private:
  using Clock = std::chrono::steady_clock;
  double& total_ms_;
  Clock::time_point start_;
};

}  // namespace legofn::detail
