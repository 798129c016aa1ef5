// NDT (paper section 2.3 step 4): the source scored against the target's cell distributions
// (eq. 8-9) in Magnusson's form, E = sum d1 exp(-d2/2 q^T C^-1 q), minimised by Newton's method
// on the analytic gradient and Hessian with a backtracking line search on E (Armijo's
// sufficient-decrease condition; the Hessian is made positive definite so every step descends).
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <vector>

#include "legofn/registration/ndt_grid.hpp"
#include "registration/methods.hpp"
#include "registration/optimizer.hpp"

namespace legofn::registration::detail {

namespace {

/// Magnusson (2009) eq. 6.8: the Gaussian-plus-uniform mixture fitted by one Gaussian.
struct ScoreConstants {
  double d1, d2;
  ScoreConstants(double outlier_ratio, double resolution_m) {
    const double c1 = 10.0 * (1.0 - outlier_ratio);
    const double c2 = outlier_ratio / (resolution_m * resolution_m * resolution_m);
    const double d3 = -std::log(c2);
    d1 = -std::log(c1 + c2) - d3;  // < 0
    d2 = -2.0 * std::log((-std::log(c1 * std::exp(-0.5) + c2) - d3) / d1);
  }
};

class NdtObjective {
 public:
  NdtObjective(const PointCloud& source, const NdtGrid& grid, const RegistrationOptions& options)
      : source_(source),
        grid_(grid),
        options_(options),
        k_(options.ndt.outlier_ratio, grid.resolution_m()) {}

  /// E (in error), gradient (in b) and Hessian (in H) at T, w.r.t. apply_increment's dx.
  LinearSystem evaluate(const Pose& T) const {
    // The cells in the source frame of T (mean R^T (mu - t), inverse covariance R^T C^-1 R):
    // a target has 10x fewer cells than the source has points, and in that frame each point's
    // derivatives need no rotation (the Jacobian [-R skew(a), R] becomes [-skew(a), I]).
    const Mat3& R = T.linear();
    std::vector<NdtGrid::Cell> in_source(grid_.size());
    for (std::size_t c = 0; c < in_source.size(); ++c) {
      const NdtGrid::Cell& cell = grid_.cells()[c];
      in_source[c].mean = R.transpose() * (cell.mean - T.translation());
      in_source[c].inverse_covariance = R.transpose() * cell.inverse_covariance * R;
    }
    return reduce_deterministic<LinearSystem>(
        source_.size(), options_.num_threads,
        [&](std::size_t i, LinearSystem& acc) { accumulate(source_[i], T, in_source, acc); });
  }

 private:
  void accumulate(const Vec3& a, const Pose& T, const std::vector<NdtGrid::Cell>& in_source,
                  LinearSystem& acc) const {
    const NdtGrid::Cell* cells[7];
    const int n = grid_.lookup(T * a, options_.ndt.neighbor_cells, cells);
    const Mat3 Sa = skew(a);
    for (int c = 0; c < n; ++c) {
      const NdtGrid::Cell& cell = in_source[grid_.index_of(cells[c])];
      const Vec3 q = a - cell.mean;  // R^T (T a - mu)
      const Mat3& Ci = cell.inverse_covariance;
      const Vec3 w = Ci * q;  // R^T C^-1 (T a - mu)
      const double m = q.dot(w);
      if (0.5 * k_.d2 * m > 30.0) continue;  // exp(-30): no contribution
      const double e = std::exp(-0.5 * k_.d2 * m);
      // dq/ddx = [-skew(a), I]: the gradient of m/2 is (a x w, w) and its Gauss-Newton part
      // [-skew(a), I]^T Ci [-skew(a), I] = [[-S skew(a), S], [S^T, Ci]] with S = skew(a) Ci.
      Vec6 gq;
      gq << a.cross(w), w;
      const Mat3 S = Sa * Ci;
      Mat6 Hq;
      Hq.topLeftCorner<3, 3>() = -S * Sa;
      Hq.topRightCorner<3, 3>() = S;
      Hq.bottomLeftCorner<3, 3>() = S.transpose();
      Hq.bottomRightCorner<3, 3>() = Ci;
      // Second derivative of the rotated point: q^T C^-1 d2q/(dw_i dw_j) = (a w^T + w a^T)/2 -
      // (w.a) I, since d2(Exp(w) a) = (e_j a_i + e_i a_j)/2 - delta_ij a at w = 0.
      Hq.topLeftCorner<3, 3>() +=
          0.5 * (a * w.transpose() + w * a.transpose()) - w.dot(a) * Mat3::Identity();
      const double f = -k_.d1 * k_.d2 * e;  // > 0
      acc.b.noalias() += f * gq;
      acc.H.noalias() += f * (Hq - k_.d2 * gq * gq.transpose());
      acc.error += k_.d1 * e;
      ++acc.count;
    }
  }

  const PointCloud& source_;
  const NdtGrid& grid_;
  const RegistrationOptions& options_;
  ScoreConstants k_;
};

/// Newton direction on a Hessian made positive definite (eigenvalues floored), so it descends.
Vec6 newton_direction(const LinearSystem& sys) {
  Eigen::SelfAdjointEigenSolver<Mat6> eig(sys.H);
  const double floor = std::max(1e-6 * eig.eigenvalues().cwiseAbs().maxCoeff(), 1e-12);
  const Vec6 values = eig.eigenvalues().cwiseAbs().cwiseMax(floor);
  const Mat6& U = eig.eigenvectors();
  return -(U * values.cwiseInverse().asDiagonal() * U.transpose() * sys.b);
}

}  // namespace

RegistrationResult align_ndt(const PointCloud& source_points, const PreparedCloud& target,
                             const RegistrationOptions& options) {
  const NdtGrid grid(target.points(), options.ndt.resolution_m, options.ndt.min_points_per_cell);
  const NdtObjective objective(source_points, grid, options);
  constexpr double kMaxStepRad = 0.1;  // a rotation step beyond ~6 degrees leaves the basin
  constexpr double kArmijo = 1e-4;
  RegistrationResult result;
  Pose T = options.T_target_source_guess;
  LinearSystem sys = objective.evaluate(T);
  for (int it = 0; it < options.max_iterations && sys.count >= 6; ++it) {
    Vec6 dx = newton_direction(sys);
    const double scale = std::min({1.0, options.ndt.max_step_m / (dx.tail<3>().norm() + 1e-300),
                                   kMaxStepRad / (dx.head<3>().norm() + 1e-300)});
    dx *= scale;
    const double slope = sys.b.dot(dx);  // < 0
    double alpha = 1.0;
    bool accepted = false;
    for (int ls = 0; ls < options.ndt.max_line_search_steps; ++ls, alpha *= 0.5) {
      const Pose trial = apply_increment(T, alpha * dx);
      LinearSystem next = objective.evaluate(trial);
      if (next.count >= 6 && next.error <= sys.error + kArmijo * alpha * slope) {
        T = trial;
        sys = next;
        accepted = true;
        break;
      }
    }
    result.iterations = it + 1;
    if (!accepted || step_converged(alpha * dx, options)) {
      // No decrease along a descent direction means we sit at the minimum to within rounding.
      result.converged = true;
      break;
    }
  }
  result.T_target_source = T;
  result.information = sys.H;
  return result;
}

}  // namespace legofn::registration::detail
