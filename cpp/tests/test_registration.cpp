#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <limits>
#include <random>

#include "legofn/core/error.hpp"
#include "legofn/registration/align.hpp"
#include "legofn/registration/ndt_grid.hpp"

namespace reg = legofn::registration;
using legofn::PointCloud;
using legofn::Pose;
using legofn::Vec3;

namespace {

/// An orchard-like scene: ground, a wall, rows of trunks (cylinders) and a box, each surface
/// sampled at random so that two samplings share no exact points.
PointCloud scene(unsigned seed, int n = 6000) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.005);
  PointCloud cloud;
  for (int i = 0; i < n; ++i) {
    const double s = u(rng), a = u(rng), b = u(rng);
    Vec3 p;
    if (s < 0.35) {
      p = Vec3(-12 + 24 * a, -12 + 24 * b, 0.0);  // ground
    } else if (s < 0.5) {
      p = Vec3(12.0, -12 + 24 * a, 4 * b);  // wall
    } else if (s < 0.6) {
      p = Vec3(-3 + 2 * a, 4 + 3 * b, 1.5);  // box top
    } else {
      const int tree = static_cast<int>(u(rng) * 12);
      const Vec3 c(-9.0 + 4.5 * (tree % 4), -6.0 + 6.0 * (tree / 4), 0.0);
      const double th = 2 * M_PI * a;
      p = c + Vec3(0.3 * std::cos(th), 0.3 * std::sin(th), 3.0 * b);  // trunk
    }
    cloud.push_back(p + Vec3(noise(rng), noise(rng), noise(rng)));
  }
  return cloud;
}

Pose make_pose(double rx, double ry, double rz, double tx, double ty, double tz) {
  Pose T = Pose::Identity();
  T.linear() = (Eigen::AngleAxisd(rz, Vec3::UnitZ()) * Eigen::AngleAxisd(ry, Vec3::UnitY()) *
                Eigen::AngleAxisd(rx, Vec3::UnitX()))
                   .toRotationMatrix();
  T.translation() = Vec3(tx, ty, tz);
  return T;
}

PointCloud transformed(const PointCloud& c, const Pose& T) {
  PointCloud out;
  for (const Vec3& p : c) out.push_back(T * p);
  return out;
}

double translation_error(const Pose& a, const Pose& b) {
  return (a.inverse() * b).translation().norm();
}
double rotation_error_deg(const Pose& a, const Pose& b) {
  return Eigen::AngleAxisd((a.inverse() * b).linear()).angle() * 180.0 / M_PI;
}

reg::RegistrationOptions options_from(const Pose& guess) {
  reg::RegistrationOptions o;
  o.T_target_source_guess = guess;
  o.downsampling_resolution_m = 0.2;
  return o;
}

class RecoversTransform : public ::testing::TestWithParam<const char*> {};

TEST_P(RecoversTransform, ForwardAndInverse) {
  const reg::Method method = reg::method_from_string(GetParam());
  const Pose T_true = make_pose(0.02, -0.03, 0.25, 1.0, -0.5, 0.1);
  const PointCloud target = scene(1);
  const PointCloud source = transformed(scene(2), T_true.inverse());  // target = T_true * source
  const Pose perturbation = make_pose(0.01, 0.02, -0.05, 0.3, -0.2, 0.05);

  // Point-to-point ICP is biased by the two independent samplings of each surface.
  const bool p2p = method == reg::Method::kIcp;
  const double max_t_m = p2p ? 0.03 : 0.01, max_r_deg = p2p ? 0.2 : 0.05;

  const auto fwd = reg::align(source, target, method, options_from(T_true * perturbation));
  EXPECT_TRUE(fwd.converged);
  EXPECT_LT(translation_error(fwd.T_target_source, T_true), max_t_m);
  EXPECT_LT(rotation_error_deg(fwd.T_target_source, T_true), max_r_deg);
  EXPECT_GT(fwd.num_inliers, 1000u);
  EXPECT_GT(fwd.fitness, 0.0);
  EXPECT_LT(fwd.fitness, 0.1);  // nearest sample of the other scan ~0.2 m away at 0.2 m voxels
  EXPECT_GT(fwd.information.determinant(), 0.0);

  const Pose T_inv = T_true.inverse();
  const auto inv = reg::align(target, source, method, options_from(T_inv * perturbation));
  EXPECT_TRUE(inv.converged);
  EXPECT_LT(translation_error(inv.T_target_source, T_inv), max_t_m);
  EXPECT_LT(rotation_error_deg(inv.T_target_source, T_inv), max_r_deg);
}

INSTANTIATE_TEST_SUITE_P(Methods, RecoversTransform,
                         ::testing::Values("icp", "plane_icp", "gicp", "faster_gicp", "ndt", "fn"));

TEST(Registration, SerialEqualsParallel) {
  const Pose T_true = make_pose(0.0, 0.0, 0.1, 0.5, 0.2, 0.0);
  const PointCloud target = scene(3);
  const PointCloud source = transformed(scene(4), T_true.inverse());
  for (const char* name : {"icp", "gicp", "faster_gicp", "ndt", "fn"}) {
    auto o = options_from(Pose::Identity());
    const auto serial = reg::align(source, target, reg::method_from_string(name), o);
    o.num_threads = 2;
    const auto parallel = reg::align(source, target, reg::method_from_string(name), o);
    EXPECT_EQ(serial.T_target_source.matrix(), parallel.T_target_source.matrix()) << name;
    EXPECT_EQ(serial.iterations, parallel.iterations) << name;
    EXPECT_EQ(serial.information, parallel.information) << name;
    EXPECT_EQ(serial.fitness, parallel.fitness) << name;
  }
}

TEST(Registration, SeedChangesOnlyTheSampling) {
  const Pose T_true = make_pose(0.0, 0.0, 0.1, 0.5, 0.2, 0.0);
  const PointCloud target = scene(5);
  const PointCloud source = transformed(scene(6), T_true.inverse());
  auto o = options_from(Pose::Identity());
  const auto a = reg::align(source, target, reg::Method::kFasterGicp, o);
  const auto a2 = reg::align(source, target, reg::Method::kFasterGicp, o);
  o.seed = 7;
  const auto b = reg::align(source, target, reg::Method::kFasterGicp, o);
  EXPECT_EQ(a.T_target_source.matrix(), a2.T_target_source.matrix());
  EXPECT_NE(a.T_target_source.matrix(), b.T_target_source.matrix());
  EXPECT_LT(translation_error(b.T_target_source, T_true), 0.02);
}

TEST(Registration, MethodNames) {
  for (const char* name : {"icp", "plane_icp", "gicp", "faster_gicp", "ndt", "fn"})
    EXPECT_EQ(reg::to_string(reg::method_from_string(name)), name);
  EXPECT_THROW(reg::method_from_string("vgicp"), legofn::InvalidInput);
}

TEST(Registration, BadInputThrows) {
  const PointCloud good = scene(7, 500);
  const reg::RegistrationOptions o;
  EXPECT_THROW(reg::align(PointCloud{}, good, reg::Method::kGicp, o), legofn::InvalidInput);
  EXPECT_THROW(reg::align(good, PointCloud(5, Vec3::Zero()), reg::Method::kIcp, o),
               legofn::InvalidInput);
  PointCloud with_nan = good;
  with_nan[3].y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(reg::align(with_nan, good, reg::Method::kGicp, o), legofn::InvalidInput);
  // 500 points that collapse into a handful of voxels.
  PointCloud clustered(500, Vec3(1.0, 2.0, 3.0));
  EXPECT_THROW(reg::align(clustered, good, reg::Method::kGicp, o), legofn::InvalidInput);
  auto bad = o;
  bad.max_correspondence_distance_m = 0.0;
  EXPECT_THROW(reg::align(good, good, reg::Method::kGicp, bad), legofn::InvalidInput);
  bad = o;
  bad.T_target_source_guess.translation().x() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(reg::align(good, good, reg::Method::kGicp, bad), legofn::InvalidInput);
}

TEST(Registration, PreparedTargetReusedGivesSameResult) {
  const Pose T_true = make_pose(0.0, 0.0, 0.05, 0.3, 0.0, 0.0);
  const PointCloud target = scene(8);
  const PointCloud source = transformed(scene(9), T_true.inverse());
  const auto o = options_from(Pose::Identity());
  const reg::PreparedCloud prepared_target(target, o);
  const reg::PreparedCloud prepared_source(source, o);
  // align() on raw clouds computes covariances lazily, for the matched points only; the
  // prepared clouds hold all of them: the results must be bit-identical.
  for (const auto method : {reg::Method::kGicp, reg::Method::kFasterGicp, reg::Method::kFn}) {
    const auto direct = reg::align(source, target, method, o);
    const auto reused = reg::align(prepared_source, prepared_target, method, o);
    EXPECT_EQ(direct.T_target_source.matrix(), reused.T_target_source.matrix())
        << reg::to_string(method);
    EXPECT_EQ(direct.information, reused.information) << reg::to_string(method);
  }
  const reg::PreparedCloud no_covs(target, o, false);
  EXPECT_THROW(reg::align(prepared_source, no_covs, reg::Method::kGicp, o), legofn::InvalidInput);
}

}  // namespace

namespace {

TEST(NdtGrid, CellsNeedFivePointsAndHoldTheirDistribution) {
  // Cell [0,1)^3 gets 6 points on a tilted plane, cell [2,3)x[0,1)^2 only 4.
  PointCloud points;
  for (int i = 0; i < 6; ++i) {
    const double u = 0.1 + 0.15 * i, v = 0.2 + 0.1 * (i % 3);
    points.emplace_back(u, v, 0.5 + 0.2 * (u - 0.5));
  }
  for (int i = 0; i < 4; ++i) points.emplace_back(2.2 + 0.1 * i, 0.5, 0.5);
  const reg::NdtGrid grid(points, 1.0, 5);
  ASSERT_EQ(grid.size(), 1u);
  const reg::NdtGrid::Cell* cells[7];
  ASSERT_EQ(grid.lookup(Vec3(0.5, 0.5, 0.5), false, cells), 1);
  EXPECT_EQ(grid.lookup(Vec3(2.5, 0.5, 0.5), false, cells), 0);
  Vec3 mean = Vec3::Zero();
  for (int i = 0; i < 6; ++i) mean += points[static_cast<std::size_t>(i)] / 6.0;
  ASSERT_EQ(grid.lookup(Vec3(0.5, 0.5, 0.5), false, cells), 1);
  EXPECT_LT((cells[0]->mean - mean).norm(), 1e-12);
  // The plane's normal is the direction of largest inverse variance, bounded by the 1% floor.
  const Vec3 normal = Vec3(-0.2, 0.0, 1.0).normalized();
  Eigen::SelfAdjointEigenSolver<legofn::Mat3> eig(cells[0]->inverse_covariance);
  EXPECT_GT(std::abs(eig.eigenvectors().col(2).dot(normal)), 0.999);
  EXPECT_NEAR(eig.eigenvalues()(2) / eig.eigenvalues()(0), 100.0, 1e-6);
  // With neighbours, a point in the empty cell next to the full one still sees it.
  EXPECT_EQ(grid.lookup(Vec3(1.5, 0.5, 0.5), true, cells), 1);
}

}  // namespace
