#pragma once

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "legofn/core/types.hpp"
#include "legofn/registration/result.hpp"
#include "legofn/util/kdtree.hpp"
#include "legofn/util/lie.hpp"
#include "util/parallel.hpp"

// Internals shared by the registration methods (not part of the public API).
namespace legofn::registration::detail {

using legofn::detail::kChunkSize;
using legofn::detail::parallel_for;
using legofn::detail::reduce_deterministic;

/// Normal equations of one linearisation: H dx = -b, error = sum of squared residuals.
struct LinearSystem {
  Mat6 H = Mat6::Zero();
  Vec6 b = Vec6::Zero();
  double error = 0.0;
  std::size_t count = 0;  ///< terms that contributed
  void add(const LinearSystem& o) {
    H += o.H;
    b += o.b;
    error += o.error;
    count += o.count;
  }
};

/// Nearest point of tree (built over points) to q within sqrt(max_sq_dist), inclusive. match holds
/// the previous iteration's match (tree.size() when none): its distance bounds the search, which
/// then only has to look for something closer, so the result is exact and, once the pose
/// settles, much cheaper. On return match is the new match, or tree.size() when none.
inline void nearest_warm_started(const KdTree& tree, const PointCloud& points, const Vec3& q,
                                 double max_sq_dist, std::size_t& match) {
  double bound = max_sq_dist;
  const std::size_t previous = match;
  if (previous < tree.size()) bound = std::min(bound, (points[previous] - q).squaredNorm());
  double sq = 0.0;
  std::size_t found = 0;
  // nextafter: the search keeps points strictly closer than its bound.
  const bool hit = tree.knn_within(q, 1, std::nextafter(bound, HUGE_VAL), &found, &sq) == 1;
  match = hit ? found : tree.size();
}

/// The exact nearest target point within a gate for each of a fixed set of queries (the
/// source points), kept from one association to the next with a certificate that makes most
/// searches unnecessary once the pose settles. After a search, slot i holds its query position
/// q0 and a lower bound r on the distance from q0 to every target point other than its match
/// (to every target point when it has none). When the query has moved by delta since, the
/// triangle inequality puts every other point at least r - delta away: the match stands while
/// d(q, match) + delta < r, and "no match" while r - delta > gate. Otherwise the slot searches
/// again. The answer is always a fresh search's; GICP's weak directions converge in steps of
/// millimetres to centimetres, far below the usual gap to the second nearest point.
class NearestCache {
 public:
  std::size_t size() const { return match_.size(); }
  /// Target index of each slot's last match, `none` (the tree's size) where there is none.
  const std::vector<std::size_t>& matches() const { return match_; }

  /// n slots without matches or certificates; none: the target tree's size.
  void reset(std::size_t n, std::size_t none) {
    none_ = none;
    match_.assign(n, none);
    second_.assign(n, none);
    q0_.assign(n, Vec3::Zero());
    r_.assign(n, -1.0);
  }

  /// Whether slot i's certificate proves its stored answer (match or none) right for query q.
  bool certified(std::size_t i, const Vec3& q, const PointCloud& points, double gate) const {
    if (r_[i] < 0.0) return false;
    constexpr double kSlack = 1e-9;  // covers the rounding of the distances: conservative
    const double delta = (q - q0_[i]).norm() + kSlack;
    if (match_[i] == none_) return r_[i] - delta > gate;
    const double d = (points[match_[i]] - q).norm();
    return d <= gate && d + delta < r_[i];
  }

  /// Slot i's nearest target point to q within gate (inclusive), or tree.size() for none.
  /// Slots are independent: different slots may be updated in parallel.
  std::size_t update(std::size_t i, const Vec3& q, const KdTree& tree, const PointCloud& points,
                     double gate) {
    if (certified(i, q, points, gate)) return match_[i];
    const std::size_t none = none_;
    std::size_t& match = match_[i];
    // The two nearest: the second gives the certificate. Searched to a quarter beyond the gate
    // so that an unmatched query is certified too; the previous two bound it when known (their
    // distances from q cover the two nearest).
    double bound = kReach * kReach * gate * gate;
    if (match != none && second_[i] != none)
      bound = std::min(bound, std::max((points[match] - q).squaredNorm(),
                                       (points[second_[i]] - q).squaredNorm()));
    bound = std::nextafter(bound, HUGE_VAL);  // the search keeps points strictly closer
    std::size_t idx[2];
    double sq[2];
    const std::size_t n = tree.knn_within(q, 2, bound, idx, sq);
    q0_[i] = q;
    const bool matched = n >= 1 && sq[0] <= gate * gate;
    match = matched ? idx[0] : none;
    second_[i] = matched && n == 2 ? idx[1] : none;
    // Points the search did not return are at least sqrt(bound) away.
    const double beyond = std::sqrt(bound);
    r_[i] = matched ? (n == 2 ? std::sqrt(sq[1]) : beyond) : (n >= 1 ? std::sqrt(sq[0]) : beyond);
    return match;
  }

 private:
  static constexpr double kReach = 1.25;
  std::size_t none_ = 0;
  std::vector<std::size_t> match_, second_;  // nearest and second nearest (when matched)
  std::vector<Vec3> q0_;
  std::vector<double> r_;  // the certificate's bound; < 0: none
};

/// Adds r^T M r, r = R r_s, of one GICP-family term, given in the source frame: r_s = R^T r and
/// M_s = R^T M R. With J_s = [skew(a), -I], H += J_s^T M_s J_s, b += J_s^T M_s r_s, which equal
/// J^T M J and J^T M r for J = residual_jacobian(T, a) = R J_s.
inline void add_source_frame_term(const Vec3& a, const Vec3& r_s, const Mat3& M_s,
                                  LinearSystem& acc) {
  const Mat3 Sa = skew(a);
  const Mat3 StM = Sa.transpose() * M_s;  // skew(a)^T M_s
  const Vec3 v = M_s * r_s;
  acc.H.topLeftCorner<3, 3>().noalias() += StM * Sa;
  acc.H.topRightCorner<3, 3>().noalias() -= StM;
  acc.H.bottomLeftCorner<3, 3>().noalias() -= StM.transpose();
  acc.H.bottomRightCorner<3, 3>() += M_s;
  acc.b.head<3>().noalias() += Sa.transpose() * v;
  acc.b.tail<3>() -= v;
  acc.error += r_s.dot(v);
  ++acc.count;
}

/// T * (Exp(dx.head<3>()), dx.tail<3>()): a rotation increment and a translation increment, both
/// in the source frame. Every method's Jacobians and its 6x6 information use this (rot, trans).
inline Pose apply_increment(const Pose& T, const Vec6& dx) {
  Pose inc = Pose::Identity();
  const double angle = dx.head<3>().norm();
  if (angle > 1e-12) inc.linear() = Eigen::AngleAxisd(angle, dx.head<3>() / angle).matrix();
  inc.translation() = dx.tail<3>();
  Pose out = T * inc;
  // Re-orthonormalise so rounding does not accumulate over many iterations.
  out.linear() = Eigen::Quaterniond(out.linear()).normalized().toRotationMatrix();
  return out;
}

inline bool step_converged(const Vec6& dx, const RegistrationOptions& o) {
  return dx.head<3>().norm() < o.rotation_eps_rad && dx.tail<3>().norm() < o.translation_eps_m;
}

/// Re-associating every iteration can end in a limit cycle instead of a fixed point: a few
/// correspondences flip at the pose the others agree on, and the iterates repeat (periods of
/// 2-3, 0.4-1.7 mm apart, on simulated orchard loops, for 64 iterations). The pose is then
/// known to within the cycle, far below the registration's accuracy (cm), so the run has
/// converged once the last kCycleWindow iterates lie within kCycleFactor times the step
/// thresholds of the current one. Unchecked, 10-18 % of fn's loop candidates on the simulated
/// scenes were rejected as "did not converge" at fitness 0.04-0.07 m^2 (true revisits).
constexpr int kCycleWindow = 8;
constexpr double kCycleFactor = 20.0;

class CycleDetector {
 public:
  /// Records the iterate; true when it and the previous kCycleWindow ones agree.
  bool settled(const Pose& T, const RegistrationOptions& o) {
    bool all_close = count_ >= kCycleWindow;
    for (int i = 0; i < std::min(count_, kCycleWindow) && all_close; ++i) {
      const Pose& P = ring_[static_cast<std::size_t>(i)];
      all_close = (P.translation() - T.translation()).norm() < kCycleFactor * o.translation_eps_m &&
                  Eigen::AngleAxisd(P.linear().transpose() * T.linear()).angle() <
                      kCycleFactor * o.rotation_eps_rad;
    }
    ring_[static_cast<std::size_t>(count_ % kCycleWindow)] = T;
    ++count_;
    return all_close;
  }
  void reset() { count_ = 0; }

 private:
  std::array<Pose, kCycleWindow> ring_;
  int count_ = 0;
};

/// Solves the damped normal equations; zero when the system is degenerate.
inline Vec6 solve_step(const LinearSystem& sys, double damping) {
  const Mat6 H = sys.H + damping * Mat6::Identity();
  const Eigen::LDLT<Mat6> ldlt(H);
  if (ldlt.info() != Eigen::Success) return Vec6::Zero();
  const Vec6 dx = ldlt.solve(-sys.b);
  return dx.allFinite() ? dx : Vec6::Zero();
}

/// Gauss-Newton over nearest-neighbour associations, re-associated every iteration.
/// The problem provides associate(T, iteration, all) (search, filter) and
/// linearize(i, T, LinearSystem&) for source point i. With filter = true the problem starts
/// with its association filter on; on convergence, if refine, it continues with every
/// association (all = true) until it converges again, so the filter speeds up the approach
/// without biasing the end point. The filtered phase ends at a step handover_factor times the
/// convergence thresholds (or once the steps stop shrinking). The information matrix is the
/// last Hessian.
template <class Problem>
RegistrationResult gauss_newton(Problem& problem, std::size_t num_source,
                                const RegistrationOptions& options, bool filter = false,
                                bool refine = true, double handover_factor = 10.0) {
  RegistrationResult result;
  Pose T = options.T_target_source_guess;
  constexpr double kDamping = 1e-6;
  constexpr std::size_t kMinTerms = 6;
  bool all = !filter;
  double last_step = std::numeric_limits<double>::infinity();
  CycleDetector cycle;
  for (int it = 0; it < options.max_iterations; ++it) {
    problem.associate(T, it, all);
    const LinearSystem sys = reduce_deterministic<LinearSystem>(
        num_source, options.num_threads,
        [&](std::size_t i, LinearSystem& acc) { problem.linearize(i, T, acc); });
    if (sys.count < kMinTerms) break;
    const Vec6 dx = solve_step(sys, kDamping);
    T = apply_increment(T, dx);
    result.iterations = it + 1;
    result.information = sys.H;
    // The filtered objective moves a little with its subset: its phase ends at a coarser step
    // or once the steps stop shrinking, and the pass over every association (or NDT, in fn)
    // settles the last digits.
    const double step = dx.norm();
    const bool filtered_done =
        !all && (step_converged(dx / handover_factor, options) || step >= last_step);
    last_step = step;
    const bool settled = all && cycle.settled(T, options);
    if (all ? step_converged(dx, options) || settled : filtered_done) {
      if (all || !refine) {
        result.converged = true;
        break;
      }
      all = true;
      cycle.reset();
    }
  }
  result.T_target_source = T;
  return result;
}

}  // namespace legofn::registration::detail
