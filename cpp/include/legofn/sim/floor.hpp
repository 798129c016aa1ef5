#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "legofn/sim/raycast.hpp"

namespace legofn::sim {

/// A uniform number in [0, 1) per world cell of cell_m: splitmix64 of the integer cell index
/// floor(p / cell_m) of the point p (dims = 1 to 3 coordinates) and the seed. World-fixed
/// randomness: the same cell gives the same number in every sweep.
double cellUniform(const double* p, int dims, double cell_m, std::uint64_t seed);

/// The floor of the simulated orchard: the soil's relief at 0.1-1 m wavelengths and grass
/// clumps, fixed in the world. Heights are above the smooth ground (the HeightGrid).
struct FloorModel {
  /// Plane waves of the relief (one entry each): wavelength, direction of the wave vector
  /// (counterclockwise from +x) and phase. The caller draws them from the world seed.
  Eigen::VectorXd wavelength_m;
  Eigen::VectorXd angle_rad;
  Eigen::VectorXd phase_rad;
  double relief_m = 0.0;        ///< std of the relief; 0 = flat soil
  double grass_height_m = 0.0;  ///< blades stand 0.3-1.3 times this high; 0 = no grass
  double grass_cover = 0.0;     ///< share of the floor under grass clumps
  std::uint64_t seed = 0;       ///< world seed, below 2^63
};

/// Heights of a FloorModel.
class Floor {
 public:
  /// Throws InvalidInput when the wave arrays differ in length.
  explicit Floor(FloorModel model);

  /// Relief of the soil at world (x, y): relief_m sqrt(2 / waves) times the sum of the waves.
  double relief(double x, double y) const;
  /// Height where a beam meets the blades at (x, y) if a clump covers it (0.1 m cells with
  /// cover share; blade heights vary in 0.03 m cells), else 0.
  double grass(double x, double y) const;
  double height(double x, double y) const { return relief(x, y) + grass(x, y); }
  /// Whether relief(x, y) + grass >= level, exactly as computed (grass = grass(x, y)). Told
  /// from a rough sum of the waves where that is clear by more than its error, as it nearly
  /// always is, and sooner when the waves summed so far settle it; the exact sines only when
  /// needed: floor beams ask for ~10^5 points a sweep.
  bool reaches(double x, double y, double grass, double level) const;
  const FloorModel& model() const { return m_; }

 private:
  using Waves = Eigen::Array<double, 4, 1>;  ///< one SIMD-friendly chunk of waves
  bool fast(double x, double y) const;

  FloorModel m_;
  int waves_ = 0;                 ///< 0 when there is no relief
  std::vector<Waves> cos_, sin_;  ///< direction cosines of each wave
  std::vector<Waves> wavelength_m_, phase_rad_;
  std::vector<Waves> wavenumber_;  ///< 2 pi / wavelength, for the rough sum
  double scale_m_ = 0.0;
  double max_arg_per_m_ = 0.0;  ///< |wave phase| grows at most this fast with |x| + |y|
  double max_phase_rad_ = 0.0;
};

/// Ranges of floor beams stopped by the relief and the grass before the smooth ground. Per
/// beam (one row each): the point where it meets the smooth ground, its unit direction, the
/// cosine of its incidence there (> 0) and that range. The beam's last stretch, where it is
/// within the floor layer's height above the ground, is sampled at 24 points (at most 3 m
/// long, from the sensor's side to the ground): the echo comes from the first point where the
/// floor stands as high as the beam. If there is none, it is the soil's relief under the beam
/// (within +-1 m along the beam). Throws InvalidInput on inconsistent sizes.
Eigen::VectorXd floorEcho(const Floor& floor, const RowMat3& points, const RowMat3& dirs,
                          const Eigen::VectorXd& cos_incidence, const Eigen::VectorXd& range_m);

}  // namespace legofn::sim
