#include "sim/foliage.hpp"

#include <algorithm>
#include <cmath>

#include "sim/hash.hpp"

namespace legofn::sim::detail {
namespace {

// The crown is a medium of leaves at kCellM resolution: each cell of the crown's frame holds
// one leaf at a fixed place and orientation (a hash of the cell). A ray crossing a cell over a
// length l is stopped there with probability 1 - exp(-density l), decided by the cell's fixed
// number u, so along any ray the free path is exponential with mean 1 / density
// (Beer-Lambert), and rays from anywhere that cross a cell agree on its leaf.
constexpr double kCellM = 0.03;

/// The k-th uniform number in [0, 1) of a cell: splitmix64's k-th step from the cell's key.
double cellUniform(std::uint64_t key, int k) {
  return mixToUniform(key + static_cast<std::uint64_t>(k + 1) * 0x9E3779B97F4A7C15ull);
}

std::uint64_t cellKey(std::uint64_t key, const Eigen::Vector3i& cell) {
  std::uint64_t h = key;
  for (int k = 0; k < 3; ++k)
    h = (h ^ static_cast<std::uint64_t>(static_cast<std::int64_t>(cell[k]))) * 0x100000001B3ull;
  return h;
}

}  // namespace

LeafHit firstLeaf(const Vec3& o, const Vec3& d, double t_in, double t_out, double density_per_m,
                  std::uint64_t key) {
  LeafHit out;
  const double t0 = std::max(t_in, 0.0);
  if (!(t_out > t0) || !(density_per_m > 0.0)) return out;
  // Amanatides-Woo traversal of the cells the ray crosses from t0 on.
  const Vec3 start = o + t0 * d;
  Eigen::Vector3i cell, step;
  Vec3 t_next, t_delta;
  for (int k = 0; k < 3; ++k) {
    cell[k] = static_cast<int>(std::floor(start[k] / kCellM));
    step[k] = d[k] >= 0.0 ? 1 : -1;
    const double inv = std::abs(d[k]) > 1e-12 ? 1.0 / std::abs(d[k]) : 1e300;
    const double boundary = (cell[k] + (step[k] > 0 ? 1 : 0)) * kCellM;
    t_next[k] = t0 + std::abs(boundary - start[k]) * inv;
    t_delta[k] = kCellM * inv;
  }
  double t_enter = t0;
  while (t_enter < t_out) {
    int axis = 0;
    if (t_next[1] < t_next[axis]) axis = 1;
    if (t_next[2] < t_next[axis]) axis = 2;
    const double t_exit = std::min(t_next[axis], t_out);
    const std::uint64_t h = cellKey(key, cell);
    // Stopped in this cell when the cell's exponential free path is shorter than the crossing.
    if (-std::log1p(-cellUniform(h, 0)) < density_per_m * (t_exit - t_enter)) {
      // The return is where the ray passes the cell's leaf (a fixed point of the cell).
      Vec3 leaf;
      for (int k = 0; k < 3; ++k) leaf[k] = (cell[k] + cellUniform(h, k + 1)) * kCellM;
      out.t = std::clamp((leaf - o).dot(d), t_enter, t_exit);
      // The leaf's orientation is fixed and random: |cos(incidence)| uniform for a random view.
      const double z = 2.0 * cellUniform(h, 4) - 1.0,
                   phi = 2.0 * 3.14159265358979 * cellUniform(h, 5);
      const double s = std::sqrt(std::max(0.0, 1.0 - z * z));
      out.normal = Vec3(s * std::cos(phi), s * std::sin(phi), z);
      out.hit = true;
      return out;
    }
    t_enter = t_next[axis];
    t_next[axis] += t_delta[axis];
    cell[axis] += step[axis];
  }
  return out;
}

}  // namespace legofn::sim::detail
