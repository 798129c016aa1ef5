#pragma once

// Internal to odometry.cpp: the matches and the three-parameter Levenberg-Marquardt step of
// the two-step odometry (split off to keep the files short).

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "legofn/core/types.hpp"
#include "legofn/odometry/odometry.hpp"
#include "legofn/util/lie.hpp"

namespace legofn::odometry_detail {

/// n . p + d = 0 is the target plane of query point q (LOAM eq. 3).
struct PlaneMatch {
  static constexpr int kDim = 1;
  Vec3 q, n;
  double d;
  void residual(const Vec3& p, Eigen::Matrix<double, 1, 1>& r,
                Eigen::Matrix<double, 1, 3>& J) const {
    r(0) = n.dot(p) + d;
    J = n.transpose();
  }
};

/// The line through a with unit direction u is the target of q (LOAM eq. 2); the residual is
/// the component of p - a perpendicular to the line, whose norm is the point-to-line distance.
struct LineMatch {
  static constexpr int kDim = 3;
  Vec3 q, a, u;
  void residual(const Vec3& p, Vec3& r, Mat3& J) const {
    J = Mat3::Identity() - u * u.transpose();
    r = J * (p - a);
  }
};

/// Local parameterisation x = (rx, ry, rz, tx, ty, tz) in the previous scan's frame:
/// T <- exp(x) * T, x restricted to `dofs`. In that frame the ground is close to z = const, so
/// step 2's moves (yaw, tx, ty) leave step 1's ground constraints (roll, pitch, tz) nearly intact.
using Dofs = std::array<int, 3>;
inline Pose apply_update(const Pose& T, const Dofs& dofs, const Vec3& delta) {
  Vec6 x = Vec6::Zero();
  for (int i = 0; i < 3; ++i) x[dofs[static_cast<std::size_t>(i)]] = delta[i];
  Pose D = Pose::Identity();
  const double angle = x.head<3>().norm();
  if (angle > 0) D.linear() = Eigen::AngleAxisd(angle, x.head<3>() / angle).toRotationMatrix();
  D.translation() = x.tail<3>();
  return D * T;
}

/// Huber cost of the matches at T; with H and g also the normal equations (restricted to dofs),
/// and with H_geometry the unweighted J^T J, which measures what the matches can observe.
template <class Match>
double accumulate(const std::vector<Match>& matches, const Pose& T, const Dofs& dofs,
                  double huber_m, Mat3* H, Vec3* g, Mat3* H_geometry = nullptr) {
  constexpr int M = Match::kDim;
  if (H) H->setZero();
  if (g) g->setZero();
  if (H_geometry) H_geometry->setZero();
  double cost = 0.0;
  for (const Match& m : matches) {
    const Vec3 p = T * m.q;
    Eigen::Matrix<double, M, 1> r;
    Eigen::Matrix<double, M, 3> J_p;
    m.residual(p, r, J_p);
    const double norm = r.norm();
    const bool inlier = norm <= huber_m;
    cost += inlier ? 0.5 * norm * norm : huber_m * (norm - 0.5 * huber_m);
    if (!H) continue;
    // d(exp(x) T q)/dx at x = 0: rotation -[p]x, translation I.
    Eigen::Matrix<double, 3, 6> J_x;
    J_x << -skew(p), Mat3::Identity();
    const Eigen::Matrix<double, M, 6> J6 = J_p * J_x;
    Eigen::Matrix<double, M, 3> J;
    for (int i = 0; i < 3; ++i) J.col(i) = J6.col(dofs[static_cast<std::size_t>(i)]);
    const double w = inlier ? 1.0 : huber_m / norm;
    const Mat3 JtJ = J.transpose() * J;
    *H += w * JtJ;
    *g += w * J.transpose() * r;
    if (H_geometry) *H_geometry += JtJ;
  }
  return cost;
}

/// Per parameter of `dofs`: 1 / (RMS distance of the matched points from the origin) for a
/// rotation, 1 for a translation. A rotation by x moves a point at lever arm L by L x, so the
/// scaled parameters are all metres.
template <class Match>
Vec3 dof_scale(const std::vector<Match>& matches, const Pose& T, const Dofs& dofs) {
  double sum_sq = 0.0;
  for (const Match& m : matches) sum_sq += (T * m.q).squaredNorm();
  const double lever_m =
      matches.empty() ? 1.0 : std::sqrt(sum_sq / static_cast<double>(matches.size()));
  Vec3 S;
  for (int i = 0; i < 3; ++i)
    S[i] = dofs[static_cast<std::size_t>(i)] < 3 ? 1.0 / std::max(lever_m, 1e-3) : 1.0;
  return S;
}

struct StepResult {
  int iterations = 0;
  int matches = 0;
  bool degenerate = false;
};

/// One LM step over three of the six parameters. associate(T) returns the matches at T; they
/// are re-found every iteration because they move with the estimate.
template <class Match, class Associate>
StepResult solve_step(Pose& T, const Dofs& dofs, const Associate& associate,
                      const OdometryConfig& cfg, double eigenvalue_min) {
  StepResult out;
  double lambda = 1e-4;
  std::vector<Match> matches;
  int since_association = cfg.reassociate_every;
  for (out.iterations = 1; out.iterations <= cfg.max_iterations; ++out.iterations) {
    // Searching correspondences dominates the cost; as LeGO-LOAM, refresh them every few
    // iterations, and always before declaring convergence.
    const bool fresh = since_association >= cfg.reassociate_every;
    if (fresh) {
      matches = associate(T);
      since_association = 0;
    }
    ++since_association;
    out.matches = static_cast<int>(matches.size());
    Mat3 H, H_geometry;
    Vec3 g;
    const double cost = accumulate(matches, T, dofs, cfg.huber_threshold_m, &H, &g, &H_geometry);
    // Degeneracy (Zhang, Kaess & Singh 2016, used by LOAM): eigen-directions of the normal
    // equations with small eigenvalues are not constrained by the data; the update is projected
    // onto the well-conditioned ones, so those directions keep their initial guess. The test
    // uses the unweighted equations: robust weights shrink while the estimate is still far off,
    // which would otherwise freeze a well-constrained problem at its initial guess.
    // The test runs on unit-free equations: z = S^-1 x with rotations times the RMS lever arm,
    // so every eigenvalue counts matches (see degeneracy_eigenvalue_min); P projects in x.
    const Vec3 S = dof_scale(matches, T, dofs);
    const Eigen::SelfAdjointEigenSolver<Mat3> eig(S.asDiagonal() * H_geometry * S.asDiagonal());
    const Eigen::Array3d keep = (eig.eigenvalues().array() >= eigenvalue_min).cast<double>();
    out.degenerate = (keep < 0.5).any();
    const Mat3 P = S.asDiagonal() * eig.eigenvectors() * keep.matrix().asDiagonal() *
                   eig.eigenvectors().transpose() * S.cwiseInverse().asDiagonal();
    bool accepted = false, converged = false;
    for (int attempt = 0; attempt < 8 && !accepted; ++attempt) {
      Mat3 A = H;
      A.diagonal() *= 1.0 + lambda;                                    // Marquardt's scaling
      A.diagonal().array() += 1e-9 * (1.0 + H.diagonal().maxCoeff());  // keeps A invertible
      const Vec3 delta = P * A.ldlt().solve(-g);
      Vec6 x = Vec6::Zero();
      for (int i = 0; i < 3; ++i) x[dofs[static_cast<std::size_t>(i)]] = delta[i];
      converged = x.head<3>().norm() < cfg.convergence_rotation_rad &&
                  x.tail<3>().norm() < cfg.convergence_translation_m;
      const Pose T_new = apply_update(T, dofs, delta);
      if (converged ||
          accumulate(matches, T_new, dofs, cfg.huber_threshold_m, nullptr, nullptr) < cost) {
        T = T_new;
        lambda = std::max(lambda * 0.3, 1e-9);
        accepted = true;
      } else {
        lambda *= 10.0;
      }
    }
    if ((!accepted || converged) && fresh) break;
    if (!accepted || converged) since_association = cfg.reassociate_every;
  }
  out.iterations = std::min(out.iterations, cfg.max_iterations);
  return out;
}

}  // namespace legofn::odometry_detail
