#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <unordered_map>
#include <vector>

#include "legofn/core/types.hpp"

namespace legofn {

/// Free space as voxels (the idea of DUFOMap): every beam of a scan is traced through a sparse
/// voxel grid from the sensor to its return, and the voxels it passed through are marked "seen
/// through". Anything later (or earlier) found inside such a voxel was not there when that beam
/// passed: it moved. Two guards keep static surfaces out of the free space:
///  - a beam stops marking hit_margin_m before its return (pose error, beam width, and grazing
///    beams that skim the surface they end on);
///  - a beam never marks a voxel within hit_inflation_voxels (Chebyshev) of a voxel another beam
///    of the same scan ended in (DUFOMap's "no pass through hits", inflated): a trunk about a
///    voxel wide is grazed by beams from every side, and a porous crown lets single beams
///    through, while the neighbouring beams of that very scan hit them. A mover that left has
///    no hits there any more.
/// Each marked voxel remembers the newest stamp (keyframe index) that marked it, so queries can
/// ignore evidence older than a window (poses drift, and the drift of a revisit is corrected
/// only later by a loop closure), and every voxel counts the scans that passed it and the scans
/// that had a return in it: a porous crown is passed by a few scans through its gaps but hit by
/// most, the place a mover left by every scan that looks there afterwards.
class FreeSpaceMap {
 public:
  /// voxel_m > 0, hit_margin_m >= 0, hit_inflation_voxels >= 0; beams are traced for at most
  /// max_range_m > 0.
  FreeSpaceMap(double voxel_m, double hit_margin_m, int hit_inflation_voxels = 1,
               double max_range_m = 1e9);

  /// Traces beams from origin_world to each end_world point. ends_no_return: points along beams
  /// that had no return (the sky), traced to their end without a margin and not counted as hits.
  void insert(const Vec3& origin_world, const PointCloud& ends_world,
              const PointCloud& ends_no_return_world, int stamp);
  /// Whether a beam stamped >= min_stamp passed through the voxel of p and, with `neighbours`,
  /// through its six face neighbours as well (free space eroded by a voxel, as DUFOMap asks a
  /// point's surroundings to be free against pose error): a beam grazing a static face ends far
  /// along it, past the margin, and passes the air in the face's voxels, but never the voxels
  /// behind the face.
  bool seen_through(const Vec3& p_world, int min_stamp = 0, bool neighbours = false) const;
  /// seen_through(p_world, 0, neighbours), and p's voxel was passed by at least
  /// min_passed_per_hit times as many scans as had a return in it (free space outweighs what
  /// was seen there, as an occupancy grid's votes).
  bool mostly_seen_through(const Vec3& p_world, bool neighbours, double min_passed_per_hit) const;
  /// Scans that passed the voxel of p_world, and scans with a return in it.
  int passed_scans(const Vec3& p_world) const { return cell_at(p_world).passed; }
  int hit_scans(const Vec3& p_world) const { return cell_at(p_world).hit; }
  /// Drops the voxels last marked before min_stamp (bounds the memory of a long run).
  void forget_before(int min_stamp);
  void clear() {
    chunks_.clear();
    size_ = 0;
    last_chunk_ = nullptr;
  }
  std::size_t size() const { return size_; }  ///< voxels marked free
  double voxel_m() const { return voxel_m_; }

 private:
  std::uint64_t key(const Vec3& p) const;
  /// Calls mark(voxel index[3]) for every voxel the beam leaves before stop_m along it.
  template <typename Mark>
  void trace(const Vec3& origin, const Vec3& end, double stop_m, Mark&& mark) const;

  double voxel_m_;
  double hit_margin_m_;
  int hit_inflation_;
  double max_range_m_;
  /// A voxel: the newest stamp that saw through it (-1: none) and its scan counts (saturating).
  struct Cell {
    int stamp = -1;
    std::uint16_t passed = 0;
    std::uint16_t hit = 0;
  };
  /// A voxel's cell (a default one if never touched), or a new chunk's slot for it.
  Cell cell(std::int64_t x, std::int64_t y, std::int64_t z) const;
  Cell cell_at(const Vec3& p_world) const;
  Cell& slot(std::int64_t x, std::int64_t y, std::int64_t z);

  /// Voxels in chunks of 8^3 (one hash look-up per chunk; a scan's passed voxels come chunk by
  /// chunk).
  static constexpr int kChunk = 8;
  using Chunk = std::array<Cell, kChunk * kChunk * kChunk>;
  std::unordered_map<std::uint64_t, std::unique_ptr<Chunk>> chunks_;
  std::size_t size_ = 0;
  std::uint64_t last_key_ = 0;  ///< slot()'s cache (chunks never move: unique_ptr)
  Chunk* last_chunk_ = nullptr;
};

}  // namespace legofn
