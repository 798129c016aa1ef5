#include "legofn/util/voxel_grid.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "legofn/core/error.hpp"

namespace legofn {

namespace {

/// Voxel -> output slot, open addressing with linear probing. Downsampling is on every
/// registration's path; std::unordered_map allocates a node per voxel and cost 2-3x as much.
class VoxelTable {
 public:
  static constexpr std::uint32_t kEmpty = UINT32_MAX;

  explicit VoxelTable(std::size_t expected) { resize(expected); }

  /// The slot of key, or kEmpty after reserving a place for it: then call insert(slot).
  std::uint32_t& find_or_reserve(const Eigen::Vector3i& key) {
    if (2 * (size_ + 1) > entries_.size()) rehash();
    std::size_t h = index(key);
    while (entries_[h].slot != kEmpty && entries_[h].key != key) h = (h + 1) & mask_;
    if (entries_[h].slot == kEmpty) {
      entries_[h].key = key;
      ++size_;
    }
    return entries_[h].slot;
  }

 private:
  struct Entry {
    Eigen::Vector3i key = Eigen::Vector3i::Zero();
    std::uint32_t slot = kEmpty;
  };

  std::size_t index(const Eigen::Vector3i& k) const {
    // Teschner et al. (2003) primes, then a Fibonacci multiply so the high bits mix all axes.
    const std::uint64_t h =
        (static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.x())) * 73856093u) ^
        (static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.y())) * 19349669u) ^
        (static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.z())) * 83492791u);
    return static_cast<std::size_t>((h * 0x9E3779B97F4A7C15ull) >> shift_);
  }

  void resize(std::size_t expected) {
    int bits = 4;
    while ((std::size_t{1} << bits) < 2 * expected) ++bits;
    entries_.assign(std::size_t{1} << bits, Entry{});
    mask_ = entries_.size() - 1;
    shift_ = 64 - bits;
  }

  void rehash() {
    std::vector<Entry> old;
    old.swap(entries_);
    resize(2 * size_ + 2);
    for (const Entry& e : old) {
      if (e.slot == kEmpty) continue;
      std::size_t h = index(e.key);
      while (entries_[h].slot != kEmpty) h = (h + 1) & mask_;
      entries_[h] = e;
    }
  }

  std::vector<Entry> entries_;
  std::size_t mask_ = 0, size_ = 0;
  int shift_ = 0;
};

}  // namespace

PointCloud voxel_downsample(const PointCloud& cloud, double resolution_m) {
  if (resolution_m <= 0.0) return cloud;
  const double inv = 1.0 / resolution_m;
  // A 0.1-0.5 m grid keeps a fifth of a LiDAR scan or less; the table grows if not.
  VoxelTable table(cloud.size() / 4 + 16);
  PointCloud sums;
  std::vector<int> counts;
  for (const Vec3& p : cloud) {
    if (!p.allFinite()) continue;
    const Eigen::Vector3i key = (p * inv).array().floor().cast<int>();
    std::uint32_t& slot = table.find_or_reserve(key);
    if (slot == VoxelTable::kEmpty) {
      slot = static_cast<std::uint32_t>(sums.size());
      sums.push_back(p);
      counts.push_back(1);
    } else {
      sums[slot] += p;
      ++counts[slot];
    }
  }
  for (std::size_t i = 0; i < sums.size(); ++i) sums[i] /= counts[i];
  return sums;
}

PointCloud voxel_downsample_capped(const PointCloud& cloud, double resolution_m, int max_points) {
  PointCloud out = voxel_downsample(cloud, resolution_m);
  if (max_points <= 0 || resolution_m <= 0.0) return out;
  // Points on surfaces thin out with the square of the voxel, on edges linearly: the square
  // root of the excess is the smallest step that can reach the budget, and a few steps do.
  for (int step = 0; step < 8 && out.size() > static_cast<std::size_t>(max_points); ++step) {
    const double excess = static_cast<double>(out.size()) / max_points;
    resolution_m *= std::max(1.1, std::sqrt(excess));
    out = voxel_downsample(cloud, resolution_m);
  }
  return out;
}

VoxelMap::VoxelMap(double resolution_m) : resolution_m_(resolution_m), inv_(1.0 / resolution_m) {
  if (!(resolution_m > 0.0)) throw InvalidInput("voxel map: resolution_m must be > 0");
}

std::size_t VoxelMap::KeyHash::operator()(const Eigen::Vector3i& k) const {
  const std::uint64_t h =
      (static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.x())) * 73856093u) ^
      (static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.y())) * 19349669u) ^
      (static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.z())) * 83492791u);
  return static_cast<std::size_t>(h * 0x9E3779B97F4A7C15ull >> 16);
}

Eigen::Vector3i VoxelMap::key(const Vec3& p) const {
  return (p * inv_).array().floor().cast<int>();  // the voxels of voxel_downsample
}

void VoxelMap::add(const PointCloud& points) {
  for (const Vec3& p : points) {
    if (!p.allFinite()) continue;
    auto [it, inserted] = slots_.try_emplace(key(p), 0u);
    if (inserted) {
      if (free_slots_.empty()) {
        it->second = static_cast<std::uint32_t>(cells_.size());
        cells_.emplace_back();
      } else {
        it->second = free_slots_.back();
        free_slots_.pop_back();
      }
    }
    Cell& c = cells_[it->second];
    c.sum += p;
    ++c.count;
  }
}

void VoxelMap::remove(const PointCloud& points) {
  for (const Vec3& p : points) {
    if (!p.allFinite()) continue;
    const auto it = slots_.find(key(p));
    if (it == slots_.end()) continue;  // never added: nothing to take away
    Cell& c = cells_[it->second];
    if (--c.count > 0) {
      c.sum -= p;
      continue;
    }
    c = Cell{};  // an emptied voxel restarts from an exact zero: no rounding carried over
    free_slots_.push_back(it->second);
    slots_.erase(it);
  }
}

PointCloud VoxelMap::centroids() const {
  PointCloud out;
  out.reserve(slots_.size());
  for (const Cell& c : cells_)
    if (c.count > 0) out.push_back(c.sum / c.count);
  return out;
}

}  // namespace legofn
