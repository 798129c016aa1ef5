#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "legofn/core/error.hpp"
#include "legofn/sim/floor.hpp"
#include "sim/fast_sin.hpp"

namespace legofn::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Waves as realism.py draws them: wavelengths 0.1-1 m, random directions and phases.
FloorModel orchardFloor(double relief_m, double grass_height_m, double grass_cover) {
  std::mt19937_64 g(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  FloorModel m;
  m.wavelength_m.resize(16);
  m.angle_rad.resize(16);
  m.phase_rad.resize(16);
  for (int i = 0; i < 16; ++i) {
    m.wavelength_m(i) = 0.1 + 0.9 * u(g);
    m.angle_rad(i) = kPi * u(g);
    m.phase_rad(i) = 2 * kPi * u(g);
  }
  m.relief_m = relief_m;
  m.grass_height_m = grass_height_m;
  m.grass_cover = grass_cover;
  m.seed = 12345;
  return m;
}

TEST(SimFloor, SineKernelsStayWithinTheirBounds) {
  std::mt19937_64 g(1);
  std::uniform_real_distribution<double> near(-10.0, 10.0), far(-1e6, 1e6);
  for (int i = 0; i < 200000; ++i) {
    const double x = i % 2 ? near(g) : far(g);
    ASSERT_NEAR(detail::fastSin(x), std::sin(x), 2.5e-16) << x;
    ASSERT_NEAR(detail::roughSin(x), std::sin(x), detail::kRoughSinError) << x;
  }
}

// Values of the numpy model (tests/unit/sim_oracle.py cell_uniform_numpy): the C++ hash is
// the same integer arithmetic, to the bit.
TEST(SimFloor, CellUniformRepeatsTheNumpyHash) {
  const double a[2] = {-3.21, 7.04}, b[2] = {123.456, -98.7}, c[2] = {0.05, 0.05};
  EXPECT_EQ(cellUniform(c, 2, 0.1, 0), 0.0);
  EXPECT_EQ(cellUniform(a, 2, 0.1, 0), 0.32157831265328873);
  EXPECT_EQ(cellUniform(b, 2, 0.1, 12345), 0.3546822299298017);
  EXPECT_EQ(cellUniform(a, 2, 0.1, 9223372036854775807ull), 0.08039623027013099);
  const double p3[3] = {1.5, -2.25, 0.75}, p1[1] = {-0.5};
  EXPECT_EQ(cellUniform(p3, 3, 0.02, 7), 0.32314195420595904);
  EXPECT_EQ(cellUniform(p1, 1, 0.03, 99), 0.7950321405094379);
}

TEST(SimFloor, ReachesAgreesWithTheExactHeightEvenAtTheMargin) {
  const Floor f(orchardFloor(0.012, 0.12, 0.06));
  std::mt19937_64 g(2);
  std::uniform_real_distribution<double> xy(-60.0, 60.0), off(-0.05, 0.05);
  for (int i = 0; i < 20000; ++i) {
    const double x = xy(g), y = xy(g), grass = f.grass(x, y), h = f.relief(x, y) + grass;
    // Levels from far off to the last ulp around the height.
    for (const double level :
         {h + off(g), h + 1e-5 * off(g), h, std::nextafter(h, 1.0), std::nextafter(h, -1.0)})
      ASSERT_EQ(f.reaches(x, y, grass, level), h >= level) << x << " " << y << " " << level;
  }
}

TEST(SimFloor, VerticalBeamStopsOnTheBladesUnderIt) {
  // Grass everywhere, flat soil: the echo is the first sample at or below the blade tops.
  const Floor f(orchardFloor(0.0, 0.12, 1.0));
  RowMat3 p(1, 3), d(1, 3);
  p << 2.34, -5.67, 0.0;
  d << 0.0, 0.0, -1.0;
  const Eigen::VectorXd r = floorEcho(f, p, d, Eigen::VectorXd::Ones(1), Eigen::VectorXd::Ones(1));
  const double blades = f.grass(2.34, -5.67), step = 0.12 * 1.3 / 23;
  EXPECT_GT(blades, 0.0);
  EXPECT_LE(1.0 - r(0), blades);
  EXPECT_GT(1.0 - r(0), blades - step - 1e-12);
}

TEST(SimFloor, BeamWithNothingInTheWayEndsAtTheSoilRelief) {
  const Floor f(orchardFloor(0.012, 0.0, 0.0));
  // A point where the soil lies below the smooth ground: a vertical beam goes down to it.
  double x = 0.0;
  while (f.relief(x, 0.0) > -0.005) x += 0.01;
  RowMat3 p(1, 3), d(1, 3);
  p << x, 0.0, 0.0;
  d << 0.0, 0.0, -1.0;
  const Eigen::VectorXd r = floorEcho(f, p, d, Eigen::VectorXd::Ones(1), Eigen::VectorXd::Ones(1));
  EXPECT_DOUBLE_EQ(r(0), 1.0 - f.relief(x, 0.0));
  // Without relief and grass nothing changes.
  const Floor flat(orchardFloor(0.0, 0.0, 0.0));
  EXPECT_EQ(floorEcho(flat, p, d, Eigen::VectorXd::Ones(1), Eigen::VectorXd::Ones(1))(0), 1.0);
}

TEST(SimFloor, RejectsInconsistentInput) {
  FloorModel m = orchardFloor(0.012, 0.12, 0.06);
  m.phase_rad.resize(3);
  EXPECT_THROW(Floor{m}, InvalidInput);
  const Floor f(orchardFloor(0.012, 0.12, 0.06));
  EXPECT_THROW(floorEcho(f, RowMat3::Zero(2, 3), RowMat3::Zero(1, 3), Eigen::VectorXd::Ones(2),
                         Eigen::VectorXd::Ones(2)),
               InvalidInput);
}

}  // namespace
}  // namespace legofn::sim
