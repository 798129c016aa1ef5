#include "legofn/dynamic/free_space_map.hpp"

#include <cmath>
#include <limits>

#include "legofn/core/error.hpp"

namespace legofn {
namespace {

constexpr std::int64_t kOffset = 1 << 20;  // 21 bits per axis: +-1e6 voxels
constexpr std::uint64_t kMask = (std::uint64_t{1} << 21) - 1;

std::uint64_t pack(std::int64_t x, std::int64_t y, std::int64_t z) {
  return ((static_cast<std::uint64_t>(x + kOffset) & kMask) << 42) |
         ((static_cast<std::uint64_t>(y + kOffset) & kMask) << 21) |
         (static_cast<std::uint64_t>(z + kOffset) & kMask);
}

}  // namespace

FreeSpaceMap::FreeSpaceMap(double voxel_m, double hit_margin_m, int hit_inflation_voxels)
    : voxel_m_(voxel_m), hit_margin_m_(hit_margin_m), hit_inflation_(hit_inflation_voxels) {
  if (!(voxel_m > 0.0) || !(hit_margin_m >= 0.0) || hit_inflation_voxels < 0)
    throw InvalidInput(
        "free-space map: voxel_m must be > 0, hit_margin_m >= 0 and hit_inflation_voxels >= 0");
}

std::uint64_t FreeSpaceMap::key(const Vec3& p) const {
  return pack(static_cast<std::int64_t>(std::floor(p.x() / voxel_m_)),
              static_cast<std::int64_t>(std::floor(p.y() / voxel_m_)),
              static_cast<std::int64_t>(std::floor(p.z() / voxel_m_)));
}

void FreeSpaceMap::insert(const Vec3& origin_world, const PointCloud& ends_world,
                          const PointCloud& ends_no_return_world, int stamp) {
  std::unordered_set<std::uint64_t> hits;
  const int r = hit_inflation_;
  hits.reserve(ends_world.size() * static_cast<std::size_t>((2 * r + 1) * (2 * r + 1)));
  for (const Vec3& p : ends_world) {
    const auto x = static_cast<std::int64_t>(std::floor(p.x() / voxel_m_));
    const auto y = static_cast<std::int64_t>(std::floor(p.y() / voxel_m_));
    const auto z = static_cast<std::int64_t>(std::floor(p.z() / voxel_m_));
    for (int dx = -r; dx <= r; ++dx)
      for (int dy = -r; dy <= r; ++dy)
        for (int dz = -r; dz <= r; ++dz) hits.insert(pack(x + dx, y + dy, z + dz));
  }
  for (const Vec3& p : ends_world)
    trace(origin_world, p, (p - origin_world).norm() - hit_margin_m_, hits, stamp);
  for (const Vec3& p : ends_no_return_world)
    trace(origin_world, p, (p - origin_world).norm(), hits, stamp);
}

void FreeSpaceMap::trace(const Vec3& origin, const Vec3& end, double stop_m,
                         const std::unordered_set<std::uint64_t>& hits, int stamp) {
  if (!(stop_m > 0.0)) return;
  const Vec3 d = end - origin;
  const double length = d.norm();
  if (!(length > 1e-9) || !std::isfinite(length)) return;
  const Vec3 dir = d / length;
  // Amanatides-Woo voxel traversal: step into the neighbouring voxel along the axis whose
  // boundary the ray crosses first; t is the distance along the ray (m).
  std::int64_t v[3], step[3];
  double t_max[3], t_delta[3];
  for (int a = 0; a < 3; ++a) {
    const double o = origin[a] / voxel_m_;
    v[a] = static_cast<std::int64_t>(std::floor(o));
    if (dir[a] > 0.0) {
      step[a] = 1;
      t_delta[a] = voxel_m_ / dir[a];
      t_max[a] = (static_cast<double>(v[a] + 1) - o) * voxel_m_ / dir[a];
    } else if (dir[a] < 0.0) {
      step[a] = -1;
      t_delta[a] = -voxel_m_ / dir[a];
      t_max[a] = (o - static_cast<double>(v[a])) * voxel_m_ / -dir[a];
    } else {
      step[a] = 0;
      t_delta[a] = t_max[a] = std::numeric_limits<double>::infinity();
    }
  }
  double t = 0.0;
  while (t < stop_m) {
    const std::uint64_t k = pack(v[0], v[1], v[2]);
    // The voxel is left at the smallest t_max: only voxels left before stop_m are passed.
    const int a =
        t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
    t = t_max[a];
    if (t > stop_m) break;
    if (!hits.count(k)) {
      auto [it, inserted] = free_.try_emplace(k, stamp);
      if (!inserted && it->second < stamp) it->second = stamp;
    }
    v[a] += step[a];
    t_max[a] += t_delta[a];
  }
}

bool FreeSpaceMap::seen_through(const Vec3& p_world, int min_stamp, bool neighbours) const {
  const auto free = [&](std::int64_t x, std::int64_t y, std::int64_t z) {
    const auto it = free_.find(pack(x, y, z));
    return it != free_.end() && it->second >= min_stamp;
  };
  const auto x = static_cast<std::int64_t>(std::floor(p_world.x() / voxel_m_));
  const auto y = static_cast<std::int64_t>(std::floor(p_world.y() / voxel_m_));
  const auto z = static_cast<std::int64_t>(std::floor(p_world.z() / voxel_m_));
  if (!free(x, y, z)) return false;
  if (!neighbours) return true;
  return free(x - 1, y, z) && free(x + 1, y, z) && free(x, y - 1, z) && free(x, y + 1, z) &&
         free(x, y, z - 1) && free(x, y, z + 1);
}

void FreeSpaceMap::forget_before(int min_stamp) {
  for (auto it = free_.begin(); it != free_.end();)
    it = it->second < min_stamp ? free_.erase(it) : std::next(it);
}

}  // namespace legofn
