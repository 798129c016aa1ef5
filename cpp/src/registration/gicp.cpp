// Point-to-point ICP, point-to-plane ICP and GICP: one Gauss-Newton loop, three residuals.
// ICP's linearize() finds the nearest target point of T * a itself, so the search and the
// accumulation share one parallel pass; GICP searches first (see GicpProblem).
#include <Eigen/LU>
#include <vector>

#include "registration/methods.hpp"
#include "registration/optimizer.hpp"

namespace legofn::registration::detail {

namespace {

/// Jacobian of r = b - T * Exp(dx) * a at dx = 0 w.r.t. (rotation, translation).
Eigen::Matrix<double, 3, 6> residual_jacobian(const Pose& T, const Vec3& a) {
  Eigen::Matrix<double, 3, 6> J;
  J.leftCols<3>() = T.linear() * skew(a);
  J.rightCols<3>() = -T.linear();
  return J;
}

/// Common part: the source, the target and the nearest-neighbour gate.
struct NearestProblem {
  const PreparedCloud& source;
  const PreparedCloud& target;
  double max_sq_dist;

  void associate(const Pose&, int, bool) {}

  /// Nearest target index of T * source[i] within the gate, or false.
  bool nearest(std::size_t i, const Pose& T, Vec3& Ta, std::size_t& j) const {
    Ta = T * source.points()[i];
    double sq = 0.0;
    return target.tree().nearest(Ta, j, sq) && sq <= max_sq_dist;
  }
};

struct IcpProblem : NearestProblem {
  void linearize(std::size_t i, const Pose& T, LinearSystem& acc) const {
    Vec3 Ta;
    std::size_t j = 0;
    if (!nearest(i, T, Ta, j)) return;
    const Vec3 r = target.points()[j] - Ta;
    const auto J = residual_jacobian(T, source.points()[i]);
    acc.H.noalias() += J.transpose() * J;
    acc.b.noalias() += J.transpose() * r;
    acc.error += r.squaredNorm();
    ++acc.count;
  }
};

struct PlaneIcpProblem : NearestProblem {
  void linearize(std::size_t i, const Pose& T, LinearSystem& acc) const {
    Vec3 Ta;
    std::size_t j = 0;
    if (!nearest(i, T, Ta, j)) return;
    const Vec3& n = target.covariances()[j].normal;
    if (n.isZero()) return;
    const double r = n.dot(target.points()[j] - Ta);
    const Vec6 J = (n.transpose() * residual_jacobian(T, source.points()[i])).transpose();
    acc.H.noalias() += J * J.transpose();
    acc.b.noalias() += J * r;
    acc.error += r * r;
    ++acc.count;
  }
};

/// GICP searches every match first, so that the covariances of exactly the matched points can be
/// computed (once, lazily) before the linearisation. The searches go through a NearestCache:
/// past the first iterations most matches are certified and not searched again.
struct GicpProblem {
  const PreparedCloud& source;
  const PreparedCloud& target;
  LazyCovariances& source_covs;
  LazyCovariances& target_covs;
  double gate;
  int num_threads;
  NearestCache& nearest;
  std::vector<std::size_t> matched_sources;

  void associate(const Pose& T, int, bool) {
    const std::size_t none = target.size();
    if (nearest.size() != source.size()) nearest.reset(source.size(), none);
    parallel_for(source.size(), num_threads, [&](std::size_t i) {
      nearest.update(i, T * source.points()[i], target.tree(), target.points(), gate);
    });
    const std::vector<std::size_t>& match = nearest.matches();
    matched_sources.clear();
    for (std::size_t i = 0; i < match.size(); ++i)
      if (match[i] != none) matched_sources.push_back(i);
    source_covs.require(matched_sources, num_threads);
    target_covs.require(match, num_threads);
  }

  void linearize(std::size_t i, const Pose& T, LinearSystem& acc) const {
    const std::size_t j = nearest.matches()[i];
    if (j == target.size()) return;
    const Mat3& R = T.linear();
    // Segal et al.: the residual's covariance is C_target + R C_source R^T (paper eq. 5).
    // Rotated into the source frame, R^T C_target R + C_source, the Jacobian [R skew(a), -R]
    // becomes [skew(a), -I]: the same H, b and error with no 6x3 products.
    const Mat3 C = R.transpose() * target_covs[j].covariance * R + source_covs[i].covariance;
    add_source_frame_term(source.points()[i],
                          R.transpose() * (target.points()[j] - T * source.points()[i]),
                          C.inverse(), acc);
  }
};

}  // namespace

RegistrationResult align_icp(const PreparedCloud& source, const PreparedCloud& target,
                             const RegistrationOptions& options) {
  const double gate = options.max_correspondence_distance_m;
  IcpProblem problem{{source, target, gate * gate}};
  return gauss_newton(problem, source.size(), options);
}

RegistrationResult align_plane_icp(const PreparedCloud& source, const PreparedCloud& target,
                                   const RegistrationOptions& options) {
  const double gate = options.max_correspondence_distance_m;
  PlaneIcpProblem problem{{source, target, gate * gate}};
  return gauss_newton(problem, source.size(), options);
}

RegistrationResult align_gicp(const PreparedCloud& source, const PreparedCloud& target,
                              LazyCovariances& source_covs, LazyCovariances& target_covs,
                              const RegistrationOptions& options, NearestCache* nearest) {
  NearestCache own;
  GicpProblem problem{source,
                      target,
                      source_covs,
                      target_covs,
                      options.max_correspondence_distance_m,
                      options.num_threads,
                      nearest != nullptr ? *nearest : own,
                      {}};
  return gauss_newton(problem, source.size(), options);
}

}  // namespace legofn::registration::detail
