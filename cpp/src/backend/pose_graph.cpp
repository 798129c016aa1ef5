#include "legofn/backend/pose_graph.hpp"

#include <ceres/ceres.h>
#include <ceres/version.h>

#include <algorithm>
#include <array>
#include <memory>

#include "legofn/core/error.hpp"

namespace legofn {
namespace {

/// Residual of a relative-pose factor: the measured T_from_to against the estimate
/// T_world_from^-1 * T_world_to, as (2 vec(dq), dt) in the from frame, whitened by the square
/// root of the information (so chi^2 = |r|^2).
class RelativePoseError {
 public:
  RelativePoseError(const Pose& T_from_to, const Mat6& sqrt_information)
      : q_meas_(T_from_to.rotation()),
        t_meas_(T_from_to.translation()),
        sqrt_info_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* q_from_p, const T* t_from_p, const T* q_to_p, const T* t_to_p,
                  T* residual_p) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q_from(q_from_p), q_to(q_to_p);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t_from(t_from_p), t_to(t_to_p);
    const Eigen::Quaternion<T> q_from_inv = q_from.conjugate();
    const Eigen::Quaternion<T> q_est = q_from_inv * q_to;
    const Eigen::Matrix<T, 3, 1> t_est = q_from_inv * (t_to - t_from);
    const Eigen::Quaternion<T> dq = q_meas_.template cast<T>().conjugate() * q_est;
    Eigen::Matrix<T, 6, 1> e;
    e.template head<3>() = T(2.0) * dq.vec();
    e.template tail<3>() = t_est - t_meas_.template cast<T>();
    Eigen::Map<Eigen::Matrix<T, 6, 1>> residual(residual_p);
    residual = sqrt_info_.template cast<T>() * e;
    return true;
  }

 private:
  Eigen::Quaterniond q_meas_;
  Vec3 t_meas_;
  Mat6 sqrt_info_;
};

Mat6 sqrt_information(const Mat6& information) {
  const Eigen::LLT<Mat6> llt(0.5 * (information + information.transpose()));
  if (llt.info() != Eigen::Success)
    throw InvalidInput("pose graph: edge information matrix is not positive definite");
  return llt.matrixU();  // U^T U = information
}

/// Geman-McClure with the GNC control parameter mu: rho(s) = mu c^2 s / (mu c^2 + s), s the
/// squared whitened residual. Quadratic for mu -> inf, the plain Geman-McClure kernel at mu = 1.
class GncGemanMcClure : public ceres::LossFunction {
 public:
  explicit GncGemanMcClure(const double* mu_c2) : mu_c2_(mu_c2) {}
  void Evaluate(double s, double rho[3]) const override {
    const double a = *mu_c2_, d = a + s;
    rho[0] = a * s / d;
    rho[1] = a * a / (d * d);
    rho[2] = -2.0 * a * a / (d * d * d);
  }

 private:
  const double* mu_c2_;
};

std::unique_ptr<ceres::LossFunction> make_loss(RobustLoss loss, double scale,
                                               const double* gnc_mu_c2) {
  switch (loss) {
    case RobustLoss::kNone:
      return nullptr;
    case RobustLoss::kHuber:
      return std::make_unique<ceres::HuberLoss>(scale);
    case RobustLoss::kCauchy:
      return std::make_unique<ceres::CauchyLoss>(scale);
    case RobustLoss::kGnc:
      return std::make_unique<GncGemanMcClure>(gnc_mu_c2);
  }
  throw InvalidInput("pose graph: unknown robust loss");
}

}  // namespace

PoseGraph::PoseGraph(const PoseGraphConfig& config) : config_(config) {
  if (config_.odometry_sigma_translation_m <= 0.0 || config_.odometry_sigma_rotation_rad <= 0.0)
    throw InvalidInput("pose graph: odometry sigmas must be positive");
  if (config_.robust_scale <= 0.0 || config_.gnc_step <= 1.0)
    throw InvalidInput("pose graph: robust_scale must be positive and gnc_step above 1");
  make_loss(config_.robust_loss, config_.robust_scale, nullptr);  // validates the value early
}

int PoseGraph::add_node(const Pose& T_world_node) {
  if (!T_world_node.matrix().allFinite()) throw InvalidInput("pose graph: node pose is not finite");
  poses_.push_back(T_world_node);
  return size() - 1;
}

void PoseGraph::check_node(int i) const {
  if (i < 0 || i >= size()) throw InvalidInput("pose graph: edge refers to a missing node");
}

void PoseGraph::add_odometry_edge(int from, int to, const Pose& T_from_to) {
  check_node(from);
  check_node(to);
  Vec6 sigma;
  sigma << Vec3::Constant(config_.odometry_sigma_rotation_rad),
      Vec3::Constant(config_.odometry_sigma_translation_m);
  const Mat6 information = sigma.cwiseInverse().cwiseAbs2().asDiagonal();
  edges_.push_back({from, to, T_from_to, information, false});
}

void PoseGraph::release_odometry_heading(int node) {
  check_node(node);
  if (config_.released_heading_sigma_rad <= 0.0)
    throw InvalidInput("pose graph: released_heading_sigma_rad must be positive");
  for (PoseGraphEdge& e : edges_) {
    if (e.robust || e.to != node || e.from != node - 1) continue;
    e.information.row(2).setZero();
    e.information.col(2).setZero();
    e.information(2, 2) =
        1.0 / (config_.released_heading_sigma_rad * config_.released_heading_sigma_rad);
  }
}

void PoseGraph::add_loop_edge(int from, int to, const Pose& T_from_to, const Mat6& information) {
  check_node(from);
  check_node(to);
  if (!T_from_to.matrix().allFinite() || !information.allFinite())
    throw InvalidInput("pose graph: loop edge is not finite");
  sqrt_information(information);  // rejects a singular information now, not inside the solve
  edges_.push_back({from, to, T_from_to, information, true});
}

bool PoseGraph::optimize() {
  if (poses_.size() < 2 || edges_.empty()) return true;
  // Parameter blocks: Eigen-ordered quaternion (x, y, z, w) and translation per node.
  std::vector<std::array<double, 4>> q(poses_.size());
  std::vector<std::array<double, 3>> t(poses_.size());
  for (size_t i = 0; i < poses_.size(); ++i) {
    const Eigen::Quaterniond qi(poses_[i].rotation());
    q[i] = {qi.x(), qi.y(), qi.z(), qi.w()};
    t[i] = {poses_[i].translation().x(), poses_[i].translation().y(), poses_[i].translation().z()};
  }
  // One loss object shared by every loop factor, so GNC can change mu between solves.
  const double c2 = config_.robust_scale * config_.robust_scale;
  double mu_c2 = c2;
  const auto loss = make_loss(config_.robust_loss, config_.robust_scale, &mu_c2);
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  double max_loop_chi2 = 0.0;
  for (const PoseGraphEdge& e : edges_) {
    auto* cost = new ceres::AutoDiffCostFunction<RelativePoseError, 6, 4, 3, 4, 3>(
        new RelativePoseError(e.T_from_to, sqrt_information(e.information)));
    const auto f = static_cast<size_t>(e.from), to = static_cast<size_t>(e.to);
    problem.AddResidualBlock(cost, e.robust ? loss.get() : nullptr, q[f].data(), t[f].data(),
                             q[to].data(), t[to].data());
    if (e.robust) max_loop_chi2 = std::max(max_loop_chi2, chi2(e));
  }
  for (size_t i = 0; i < poses_.size(); ++i) {
    if (!problem.HasParameterBlock(q[i].data())) continue;  // a node without edges
#if CERES_VERSION_MAJOR > 2 || (CERES_VERSION_MAJOR == 2 && CERES_VERSION_MINOR >= 1)
    problem.SetManifold(q[i].data(), new ceres::EigenQuaternionManifold);
#else
    problem.SetParameterization(q[i].data(), new ceres::EigenQuaternionParameterization);
#endif
  }
  if (problem.HasParameterBlock(q[0].data())) {
    problem.SetParameterBlockConstant(q[0].data());
    problem.SetParameterBlockConstant(t[0].data());
  }

  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.max_num_iterations = config_.max_iterations;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  // GNC: mu starts where every loop is in the kernel's convex region (mu c^2 >= max chi^2 / 2)
  // and shrinks to 1, each solve warm-started from the previous one.
  double mu =
      config_.robust_loss == RobustLoss::kGnc ? std::max(1.0, 2.0 * max_loop_chi2 / c2) : 1.0;
  while (true) {
    mu_c2 = mu * c2;
    ceres::Solve(options, &problem, &summary);
    if (!summary.IsSolutionUsable()) return false;
    if (mu <= 1.0) break;
    mu = std::max(1.0, mu / config_.gnc_step);
  }

  for (size_t i = 0; i < poses_.size(); ++i) {
    Pose T = Pose::Identity();
    T.linear() =
        Eigen::Quaterniond(q[i][3], q[i][0], q[i][1], q[i][2]).normalized().toRotationMatrix();
    T.translation() = Vec3(t[i][0], t[i][1], t[i][2]);
    poses_[i] = T;
  }
  return true;
}

double PoseGraph::chi2(const PoseGraphEdge& edge) const {
  const RelativePoseError error(edge.T_from_to, sqrt_information(edge.information));
  const Eigen::Quaterniond qf(pose(edge.from).rotation()), qt(pose(edge.to).rotation());
  const Vec3 tf = pose(edge.from).translation(), tt = pose(edge.to).translation();
  Vec6 r;
  error(qf.coeffs().data(), tf.data(), qt.coeffs().data(), tt.data(), r.data());
  return r.squaredNorm();
}

}  // namespace legofn
