#pragma once
// Internal: running a task beside the calling thread within the run's thread budget.
#include <omp.h>

#include <future>
#include <utility>

namespace legofn::detail {

/// std::async on its own thread when the run may use more than one (the OpenMP thread count,
/// which the run's thread option sets), else deferred: get() runs it on the caller's thread.
/// The result is the same either way; only when it is computed differs.
template <class F>
auto run_beside(F&& task) {
  const auto policy = omp_get_max_threads() > 1 ? std::launch::async : std::launch::deferred;
  return std::async(policy, std::forward<F>(task));
}

}  // namespace legofn::detail
