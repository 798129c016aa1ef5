// Floor of the simulator: the soil's relief and the grass clumps, and the floor beams' echoes.
// The arithmetic follows python/legofn/sim/realism.py's numpy model (kept as the oracle in
// tests/unit/sim_oracle.py) operation by operation, and the file is built without contracting
// a * b + c into fused multiply-adds (cpp/CMakeLists.txt), so that the grass hashes see the
// same sample points bit for bit; only the relief's sines differ, within 2 ulp.
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <utility>

#include "legofn/core/error.hpp"
#include "legofn/sim/floor.hpp"
#include "sim/fast_sin.hpp"
#include "sim/hash.hpp"

namespace legofn::sim {
namespace {

constexpr double kTwoPi = 6.283185307179586;  // 2 * np.pi
constexpr double kClumpCellM = 0.1;           // grass clumps: covered or not per cell
constexpr double kBladeCellM = 0.03;          // blade height varies per cell
constexpr int kSamples = 24;                  // along the last stretch of a floor beam
constexpr double kPathMaxM = 3.0;

/// floor(v) as int64, two's complement bits. NaN and values outside int64 give INT64_MIN,
/// as numpy's astype(np.int64) does on x86; world points never get there. (Truncation and a
/// correction, not std::floor: that is a library call without SSE4.1, and the grass needs
/// two cell indices per sample.)
std::uint64_t cellIndex(double v) {
  if (!(v >= -0x1.0p63 && v < 0x1.0p63)) return std::uint64_t{1} << 63;
  auto i = static_cast<std::int64_t>(v);  // towards zero
  if (static_cast<double>(i) > v) --i;
  return static_cast<std::uint64_t>(i);
}

constexpr std::uint64_t kAxis[3] = {0x9E3779B97F4A7C15ull, 0xC2B2AE3D27D4EB4Full,
                                    0x165667B19E3779F9ull};

void check(bool ok, const std::string& what) {
  if (!ok) throw InvalidInput("sim::floor: " + what);
}

}  // namespace

double cellUniform(const double* p, int dims, double cell_m, std::uint64_t seed) {
  std::uint64_t z = seed;
  for (int k = 0; k < dims && k < 3; ++k) z ^= cellIndex(p[k] / cell_m) * kAxis[k];
  return detail::mixToUniform(z);
}

Floor::Floor(FloorModel model) : m_(std::move(model)) {
  const auto k = m_.wavelength_m.size();
  check(m_.angle_rad.size() == k && m_.phase_rad.size() == k,
        "wavelength, angle and phase arrays of different lengths");
  if (!(m_.relief_m > 0) || k == 0) return;
  waves_ = static_cast<int>(k);
  scale_m_ = m_.relief_m * std::sqrt(2.0 / static_cast<double>(k));
  const auto chunks =
      static_cast<size_t>((k + Waves::SizeAtCompileTime - 1) / Waves::SizeAtCompileTime);
  // Padding waves (wavelength 1, phase 0) are evaluated but never summed.
  cos_.assign(chunks, Waves::Zero());
  sin_.assign(chunks, Waves::Zero());
  wavelength_m_.assign(chunks, Waves::Ones());
  phase_rad_.assign(chunks, Waves::Zero());
  wavenumber_.assign(chunks, Waves::Constant(kTwoPi));
  for (Eigen::Index i = 0; i < k; ++i) {
    const auto c = static_cast<size_t>(i / Waves::SizeAtCompileTime);
    const auto j = i % Waves::SizeAtCompileTime;
    cos_[c](j) = std::cos(m_.angle_rad(i));
    sin_[c](j) = std::sin(m_.angle_rad(i));
    wavelength_m_[c](j) = m_.wavelength_m(i);
    phase_rad_[c](j) = m_.phase_rad(i);
    wavenumber_[c](j) = kTwoPi / m_.wavelength_m(i);
    max_arg_per_m_ = std::max(max_arg_per_m_, kTwoPi / std::abs(m_.wavelength_m(i)));
    max_phase_rad_ = std::max(max_phase_rad_, std::abs(m_.phase_rad(i)));
  }
}

bool Floor::fast(double x, double y) const {
  // The wave phases stay small enough for the kernels' reduction within ~15 km of the origin.
  return (std::abs(x) + std::abs(y)) * max_arg_per_m_ * (1 + 1e-9) + max_phase_rad_ <
         detail::kFastSinMaxArg;
}

double Floor::relief(double x, double y) const {
  if (waves_ == 0) return 0.0;
  const bool fast_sin = fast(x, y);
  double sum = 0.0;
  int done = 0;
  for (size_t c = 0; done < waves_; ++c) {
    // The numpy model's expression, in its order of operations.
    const Waves arg = kTwoPi * (cos_[c] * x + sin_[c] * y) / wavelength_m_[c] + phase_rad_[c];
    const Waves v = fast_sin ? detail::fastSin(arg) : Waves(arg.sin());
    const int n = std::min(waves_ - done, static_cast<int>(v.size()));
    for (int j = 0; j < n; ++j) sum += v(j);  // wave by wave, as numpy sums them
    done += n;
  }
  return sum * scale_m_;
}

bool Floor::reaches(double x, double y, double grass, double level) const {
  if (waves_ > 0 && fast(x, y)) {
    // In units of the sum of sines: the relief must make up `need`. The rough sines are off
    // by at most kRoughSinError (their arguments, with 2 pi / wavelength folded, by 1e-9),
    // the exact ones by 3e-16; those not yet summed lie in [-1, 1]; slack covers rounding.
    const double need = (level - grass) / scale_m_, slack = 1e-9;
    double sum = 0.0;
    for (int c = 0, done = 0;; ++c) {
      const double spread =
          static_cast<double>(waves_ - done) + done * detail::kRoughSinError + slack;
      if (sum + spread < need) return false;
      if (sum - spread > need) return true;
      if (done == waves_) break;
      const Waves v =
          detail::roughSin(Waves((cos_[c] * x + sin_[c] * y) * wavenumber_[c] + phase_rad_[c]));
      const int n = std::min(waves_ - done, static_cast<int>(v.size()));
      for (int j = 0; j < n; ++j) sum += v(j);
      done += n;
    }
  }
  return relief(x, y) + grass >= level;  // too close to call (or no relief, or far out)
}

double Floor::grass(double x, double y) const {
  if (!(m_.grass_height_m > 0 && m_.grass_cover > 0)) return 0.0;
  const double p[2] = {x, y};
  if (!(cellUniform(p, 2, kClumpCellM, m_.seed) < m_.grass_cover)) return 0.0;
  const std::uint64_t blade_seed = (m_.seed + 1) & ~(std::uint64_t{1} << 63);  // seed + 1
  return m_.grass_height_m * (0.3 + cellUniform(p, 2, kBladeCellM, blade_seed));
}

Eigen::VectorXd floorEcho(const Floor& floor, const RowMat3& points, const RowMat3& dirs,
                          const Eigen::VectorXd& cos_incidence, const Eigen::VectorXd& range_m) {
  const Eigen::Index n = points.rows();
  check(dirs.rows() == n && cos_incidence.size() == n && range_m.size() == n,
        "points, directions, cosines and ranges of different lengths");
  const FloorModel& m = floor.model();
  // The floor layer: the tallest blades, or three relief stds where there is no grass.
  const double top = std::max(m.grass_height_m * 1.3, 3 * m.relief_m);
  // Sample positions from the sensor's side (1) to the ground (0), as np.linspace(1, 0, 24).
  std::array<double, kSamples> along{};
  for (int j = 0; j + 1 < kSamples; ++j) along[j] = j * (-1.0 / (kSamples - 1)) + 1.0;
  Eigen::VectorXd out = range_m;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double c = cos_incidence(i);
    const double path = std::min(top / c, kPathMaxM);
    double shift = 0.0;
    for (int j = 0; j < kSamples; ++j) {
      const double s = path * along[j];  // back along the beam from the smooth ground
      const double x = points(i, 0) - s * dirs(i, 0), y = points(i, 1) - s * dirs(i, 1);
      const double beam = s * c;  // the beam's height above the smooth ground there
      const double grass = floor.grass(x, y);
      if (floor.reaches(x, y, grass, beam)) {
        shift = s;
        break;
      }
      if (j + 1 == kSamples)  // no clump on the way: the relief under the beam
        shift = std::clamp((floor.relief(x, y) + grass) / c, -1.0, 1.0);
    }
    out(i) -= shift;
  }
  return out;
}

}  // namespace legofn::sim
