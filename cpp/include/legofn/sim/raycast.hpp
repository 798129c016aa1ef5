#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace legofn::sim {

using RowMat3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using RowMat9 = Eigen::Matrix<double, Eigen::Dynamic, 9, Eigen::RowMajor>;
using RowMatX = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

enum class Shape : int { kCylinder = 0, kBox = 1, kEllipsoid = 2 };

/// Primitives of one shape, one row each.
/// - cylinder: center = centre of the base, size = (radius, radius, height), vertical axis;
/// - box: center, size = half extents along its own axes, rotated by yaw about z;
/// - ellipsoid: center, size = semi-axes, rotated by yaw; density_per_m > 0 makes it porous
///   (a crown of fixed leaves: a beam stops at the first leaf it meets, after an exponential
///   free path of mean 1 / density, or passes).
struct PrimitiveSet {
  Shape shape = Shape::kCylinder;
  RowMat3 center;
  RowMat3 size;
  Eigen::VectorXd yaw_rad;
  Eigen::VectorXd density_per_m;
};

/// Ground height on a regular grid (node (i, j) at origin + cell * (i, j)), bilinear between
/// nodes and clamped to the edge values outside.
struct HeightGrid {
  RowMatX heights_m;
  double origin_x_m = 0.0;
  double origin_y_m = 0.0;
  double cell_m = 1.0;
};

/// One sweep of a spinning LiDAR: beams (rows, ascending elevation) fired at each column's
/// azimuth, with the sensor pose at that column's firing time (motion distortion).
struct Sweep {
  Eigen::VectorXd elevation_rad;  ///< rows
  Eigen::VectorXd azimuth_rad;    ///< cols, evenly spaced, decreasing (clockwise spin)
  RowMat3 origins;                ///< cols x 3, sensor position in the world
  RowMat9 rotations;              ///< cols x 9, R_world_lidar row-major
  double min_range_m = 0.0;
  double max_range_m = 100.0;
};

struct CastOptions {
  bool porous_foliage = true;
  /// Which cells of a crown hold a leaf, and where, is a hash of (seed, primitive, cell): the
  /// leaves are fixed in the crown's frame, like real ones, whatever the ray or sweep.
  std::uint64_t seed = 0;
};

/// Per ray, ray = row * cols + col.
struct CastResult {
  static constexpr int kGround = -1;
  static constexpr int kNothing = -2;
  Eigen::VectorXd range_m;        ///< +inf when nothing is hit
  Eigen::VectorXi set;            ///< index into the primitive sets, kGround or kNothing
  Eigen::VectorXi index;          ///< primitive within its set (-1 for ground / nothing)
  Eigen::VectorXd cos_incidence;  ///< |cos| of the angle between beam and surface normal
  Eigen::VectorXi foliage;        ///< 1 when the return came from inside a porous crown
};

/// Casts every beam of the sweep against the ground and the primitives; nearest hit wins.
/// Throws InvalidInput on inconsistent sizes.
CastResult castSweep(const std::vector<PrimitiveSet>& sets, const HeightGrid& ground,
                     const Sweep& sweep, const CastOptions& options);

}  // namespace legofn::sim
