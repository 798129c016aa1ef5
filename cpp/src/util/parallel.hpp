#pragma once
// Internal: the run's threads: deterministic parallel loops and a task beside the caller.
#include <omp.h>

#include <algorithm>
#include <cstddef>
#include <future>
#include <utility>
#include <vector>

namespace legofn::detail {

/// Fixed-size chunks, summed in index order: the result is bit-identical for any thread count.
constexpr std::size_t kChunkSize = 256;

template <class Accumulator, class PerItem>
Accumulator reduce_deterministic(std::size_t n, int num_threads, PerItem&& per_item) {
  const std::size_t num_chunks = (n + kChunkSize - 1) / kChunkSize;
  std::vector<Accumulator> partial(num_chunks);
#pragma omp parallel for num_threads(std::max(1, num_threads)) schedule(dynamic, 4)
  for (std::ptrdiff_t c = 0; c < static_cast<std::ptrdiff_t>(num_chunks); ++c) {
    const std::size_t begin = static_cast<std::size_t>(c) * kChunkSize;
    const std::size_t end = std::min(n, begin + kChunkSize);
    for (std::size_t i = begin; i < end; ++i) per_item(i, partial[static_cast<std::size_t>(c)]);
  }
  Accumulator total;
  for (const Accumulator& p : partial) total.add(p);
  return total;
}

/// Runs per_item(i) for i in [0, n) in parallel; for work that writes only to slot i.
/// Fewer than two chunks' worth runs on the calling thread: a parallel region costs more than
/// it saves there (and GICP's on-demand covariances often have nothing left to compute).
template <class PerItem>
void parallel_for(std::size_t n, int num_threads, PerItem&& per_item) {
  if (n < 2 * kChunkSize) {
    for (std::size_t i = 0; i < n; ++i) per_item(i);
    return;
  }
#pragma omp parallel for num_threads(std::max(1, num_threads)) schedule(dynamic, kChunkSize)
  for (std::ptrdiff_t i = 0; i < static_cast<std::ptrdiff_t>(n); ++i)
    per_item(static_cast<std::size_t>(i));
}

/// std::async on its own thread when the run may use more than one (the OpenMP thread count,
/// which the run's thread option sets), else deferred: get() runs it on the caller's thread.
/// The result is the same either way; only when it is computed differs.
template <class F>
auto run_beside(F&& task) {
  const auto policy = omp_get_max_threads() > 1 ? std::launch::async : std::launch::deferred;
  return std::async(policy, std::forward<F>(task));
}

}  // namespace legofn::detail
