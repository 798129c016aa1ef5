#include "legofn/dynamic/free_space_map.hpp"

#include <algorithm>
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

FreeSpaceMap::FreeSpaceMap(double voxel_m, double hit_margin_m, int hit_inflation_voxels,
                           double max_range_m)
    : voxel_m_(voxel_m),
      hit_margin_m_(hit_margin_m),
      hit_inflation_(hit_inflation_voxels),
      max_range_m_(max_range_m) {
  if (!(voxel_m > 0.0) || !(hit_margin_m >= 0.0) || hit_inflation_voxels < 0 ||
      !(max_range_m > 0.0))
    throw InvalidInput(
        "free-space map: voxel_m and max_range_m must be > 0, hit_margin_m and "
        "hit_inflation_voxels >= 0");
}

std::uint64_t FreeSpaceMap::key(const Vec3& p) const {
  return pack(static_cast<std::int64_t>(std::floor(p.x() / voxel_m_)),
              static_cast<std::int64_t>(std::floor(p.y() / voxel_m_)),
              static_cast<std::int64_t>(std::floor(p.z() / voxel_m_)));
}

namespace {

std::int64_t floor_div(std::int64_t a, std::int64_t b) {
  return a >= 0 ? a / b : -((-a + b - 1) / b);
}

}  // namespace

FreeSpaceMap::Cell FreeSpaceMap::cell(std::int64_t x, std::int64_t y, std::int64_t z) const {
  const std::int64_t cx = floor_div(x, kChunk), cy = floor_div(y, kChunk),
                     cz = floor_div(z, kChunk);
  const auto it = chunks_.find(pack(cx, cy, cz));
  if (it == chunks_.end()) return Cell{};
  return (
      *it->second)[((x - cx * kChunk) * kChunk + (y - cy * kChunk)) * kChunk + (z - cz * kChunk)];
}

FreeSpaceMap::Cell FreeSpaceMap::cell_at(const Vec3& p) const {
  return cell(static_cast<std::int64_t>(std::floor(p.x() / voxel_m_)),
              static_cast<std::int64_t>(std::floor(p.y() / voxel_m_)),
              static_cast<std::int64_t>(std::floor(p.z() / voxel_m_)));
}

FreeSpaceMap::Cell& FreeSpaceMap::slot(std::int64_t x, std::int64_t y, std::int64_t z) {
  const std::int64_t cx = floor_div(x, kChunk), cy = floor_div(y, kChunk),
                     cz = floor_div(z, kChunk);
  const std::uint64_t k = pack(cx, cy, cz);
  // A scan's voxels come in runs along z within a chunk: the last chunk is asked again first.
  if (k != last_key_ || !last_chunk_) {
    auto& c = chunks_[k];
    if (!c) c = std::make_unique<Chunk>();
    last_key_ = k;
    last_chunk_ = c.get();
  }
  return (
      *last_chunk_)[((x - cx * kChunk) * kChunk + (y - cy * kChunk)) * kChunk + (z - cz * kChunk)];
}

namespace {

/// A dense box of voxels around one scan's beams, one bit each: the scan's hits and the voxels
/// its beams passed, so each beam step costs a bit test instead of a hash look-up (a hash map
/// per step took ~0.3 s per 16-beam keyframe); the global map is then updated once per voxel
/// the scan passed.
class LocalGrid {
 public:
  LocalGrid(const std::int64_t lo[3], const std::int64_t hi[3]) {
    for (int a = 0; a < 3; ++a) {
      lo_[a] = lo[a];
      size_[a] = hi[a] - lo[a] + 1;
    }
    words_.assign(static_cast<std::size_t>((size_[0] * size_[1] * size_[2] + 63) / 64), 0);
  }
  /// Index of a voxel, or -1 outside the box.
  std::int64_t index(std::int64_t x, std::int64_t y, std::int64_t z) const {
    x -= lo_[0], y -= lo_[1], z -= lo_[2];
    if (x < 0 || y < 0 || z < 0 || x >= size_[0] || y >= size_[1] || z >= size_[2]) return -1;
    return (x * size_[1] + y) * size_[2] + z;
  }
  bool test(std::int64_t i) const { return (words_[i >> 6] >> (i & 63)) & 1u; }
  void set(std::int64_t i) { words_[i >> 6] |= std::uint64_t{1} << (i & 63); }
  /// Calls f(x, y, z) for every set voxel.
  template <typename F>
  void for_each(F&& f) const {
    for (std::size_t w = 0; w < words_.size(); ++w) {
      for (std::uint64_t bits = words_[w]; bits; bits &= bits - 1) {
        std::int64_t i = static_cast<std::int64_t>(w * 64) + __builtin_ctzll(bits);
        const std::int64_t z = i % size_[2] + lo_[2];
        i /= size_[2];
        f(i / size_[1] + lo_[0], i % size_[1] + lo_[1], z);
      }
    }
  }

 private:
  std::int64_t lo_[3], size_[3];
  std::vector<std::uint64_t> words_;
};

}  // namespace

void FreeSpaceMap::insert(const Vec3& origin_world, const PointCloud& ends_world,
                          const PointCloud& ends_no_return_world, int stamp) {
  // The box of the beams as traced (cut at max_range_m), grown by the hit inflation.
  Vec3 lo = origin_world, hi = origin_world;
  const auto extend = [&](const PointCloud& ends) {
    for (const Vec3& p : ends) {
      const Vec3 d = p - origin_world;
      const double n = d.norm();
      const Vec3 q = n > max_range_m_ ? Vec3(origin_world + d * (max_range_m_ / n)) : p;
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
  };
  extend(ends_world);
  extend(ends_no_return_world);
  const int r = hit_inflation_;
  std::int64_t vlo[3], vhi[3];
  for (int a = 0; a < 3; ++a) {
    vlo[a] = static_cast<std::int64_t>(std::floor(lo[a] / voxel_m_)) - r - 1;
    vhi[a] = static_cast<std::int64_t>(std::floor(hi[a] / voxel_m_)) + r + 1;
  }
  LocalGrid hits(vlo, vhi), passed(vlo, vhi), returns(vlo, vhi);
  for (const Vec3& p : ends_world) {
    const auto x = static_cast<std::int64_t>(std::floor(p.x() / voxel_m_));
    const auto y = static_cast<std::int64_t>(std::floor(p.y() / voxel_m_));
    const auto z = static_cast<std::int64_t>(std::floor(p.z() / voxel_m_));
    if (const std::int64_t i = returns.index(x, y, z); i >= 0) returns.set(i);
    for (int dx = -r; dx <= r; ++dx)
      for (int dy = -r; dy <= r; ++dy)
        for (int dz = -r; dz <= r; ++dz)
          if (const std::int64_t i = hits.index(x + dx, y + dy, z + dz); i >= 0) hits.set(i);
  }
  const auto mark = [&](const std::int64_t v[3]) {
    const std::int64_t i = hits.index(v[0], v[1], v[2]);
    if (i >= 0 && !hits.test(i)) passed.set(i);
  };
  for (const Vec3& p : ends_world)
    trace(origin_world, p, (p - origin_world).norm() - hit_margin_m_, mark);
  for (const Vec3& p : ends_no_return_world)
    trace(origin_world, p, (p - origin_world).norm(), mark);
  constexpr std::uint16_t kMaxCount = 0xffff;
  passed.for_each([&](std::int64_t x, std::int64_t y, std::int64_t z) {
    Cell& c = slot(x, y, z);
    if (c.stamp < 0) ++size_;
    if (c.stamp < stamp) c.stamp = stamp;
    if (c.passed < kMaxCount) ++c.passed;
  });
  returns.for_each([&](std::int64_t x, std::int64_t y, std::int64_t z) {
    Cell& c = slot(x, y, z);
    if (c.hit < kMaxCount) ++c.hit;
  });
}

template <typename Mark>
void FreeSpaceMap::trace(const Vec3& origin, const Vec3& end, double stop_m, Mark&& mark) const {
  stop_m = std::min(stop_m, max_range_m_);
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
  for (;;) {
    // The voxel is left at the smallest t_max: only voxels left before stop_m are passed.
    const int a =
        t_max[0] < t_max[1] ? (t_max[0] < t_max[2] ? 0 : 2) : (t_max[1] < t_max[2] ? 1 : 2);
    if (t_max[a] > stop_m) break;
    mark(v);
    v[a] += step[a];
    t_max[a] += t_delta[a];
  }
}

bool FreeSpaceMap::seen_through(const Vec3& p_world, int min_stamp, bool neighbours) const {
  const auto free = [&](std::int64_t x, std::int64_t y, std::int64_t z) {
    const int s = cell(x, y, z).stamp;
    return s >= 0 && s >= min_stamp;
  };
  const auto x = static_cast<std::int64_t>(std::floor(p_world.x() / voxel_m_));
  const auto y = static_cast<std::int64_t>(std::floor(p_world.y() / voxel_m_));
  const auto z = static_cast<std::int64_t>(std::floor(p_world.z() / voxel_m_));
  if (!free(x, y, z)) return false;
  if (!neighbours) return true;
  return free(x - 1, y, z) && free(x + 1, y, z) && free(x, y - 1, z) && free(x, y + 1, z) &&
         free(x, y, z - 1) && free(x, y, z + 1);
}

bool FreeSpaceMap::mostly_seen_through(const Vec3& p_world, bool neighbours,
                                       double min_passed_per_hit) const {
  if (!seen_through(p_world, 0, neighbours)) return false;
  const Cell c = cell_at(p_world);
  return c.passed >= min_passed_per_hit * c.hit;
}

void FreeSpaceMap::forget_before(int min_stamp) {
  last_chunk_ = nullptr;
  for (auto it = chunks_.begin(); it != chunks_.end();) {
    bool any = false;
    for (Cell& c : *it->second) {
      if (c.stamp >= 0 && c.stamp < min_stamp) {
        c = Cell{};
        --size_;
      }
      any = any || c.stamp >= 0;
    }
    it = any ? std::next(it) : chunks_.erase(it);
  }
}

}  // namespace legofn
