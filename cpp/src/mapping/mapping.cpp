#include "legofn/mapping/mapping.hpp"
#include "legofn/util/lie.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

#include "legofn/core/error.hpp"

namespace legofn {
namespace {

using Mat36 = Eigen::Matrix<double, 3, 6>;

/// d(p_world)/d(xi) for the perturbation R <- exp(w) R, t <- t + v of T = (R, t), xi = (w, v):
/// a rotation about the sensor, as LOAM's (R, t) parameters. A rotation about the world origin
/// (T <- exp(xi) T) would be nearly a translation far from the origin: its Jacobian grows with
/// the distance travelled, the eigen-directions mix rotation and translation, and the sensor's
/// own yaw gets a small eigenvalue, so the degeneracy test froze it ~50 m from the origin.
Mat36 point_jacobian(const Vec3& p_world, const Vec3& t_world_lidar) {
  Mat36 J;
  J << -skew(p_world - t_world_lidar), Mat3::Identity();
  return J;
}

/// Normal equations H dx = -g of one iteration, with the Huber weight on each residual.
struct NormalEquations {
  Mat6 H = Mat6::Zero();
  Vec6 g = Vec6::Zero();
  int num_edge = 0, num_surf = 0;

  void add(const Eigen::Ref<const Eigen::MatrixXd>& J, const Eigen::Ref<const Eigen::VectorXd>& r,
           double huber_delta_m) {
    const double norm = r.norm();
    const double w = norm <= huber_delta_m ? 1.0 : huber_delta_m / norm;
    H.noalias() += w * J.transpose() * J;
    g.noalias() += w * J.transpose() * r;
  }
};

struct Neighbourhood {
  Vec3 mean = Vec3::Zero();
  Mat3 covariance = Mat3::Zero();
  std::array<Vec3, 16> points{};
  size_t count = 0;
};

/// The k nearest map points of q, all within max_distance_m; false otherwise (LOAM's test).
bool neighbourhood(const KdTree& tree, const PointCloud& map, const Vec3& q,
                   const MappingConfig& config, Neighbourhood& n) {
  std::array<size_t, 16> idx{};
  std::array<double, 16> sq{};
  const size_t k = static_cast<size_t>(std::clamp(config.num_neighbors, 3, 16));
  const double max_sq = config.max_neighbor_distance_m * config.max_neighbor_distance_m;
  // Bounded search (inclusive bound): the same k nearest when all are within max_sq, found
  // faster, and fewer than k otherwise.
  n.count = tree.knn_within(q, k, std::nextafter(max_sq, HUGE_VAL), idx.data(), sq.data());
  if (n.count < k || sq[n.count - 1] > max_sq) return false;
  n.mean.setZero();
  for (size_t i = 0; i < n.count; ++i) {
    n.points[i] = map[idx[i]];
    n.mean += n.points[i];
  }
  n.mean /= static_cast<double>(n.count);
  n.covariance.setZero();
  for (size_t i = 0; i < n.count; ++i) {
    const Vec3 d = n.points[i] - n.mean;
    n.covariance += d * d.transpose();
  }
  n.covariance /= static_cast<double>(n.count);
  return true;
}

/// A feature point matched to a line (edge) or plane (surf) of the sub-map. Edge: the residual
/// is P (T p - point_m), P removing the along-line component. Surf: n . (T p) + d.
struct Correspondence {
  Vec3 p_lidar;
  Mat3 P;        // edge only
  Vec3 point_m;  // edge: the neighbours' mean
  Vec3 normal;   // surf only
  double d = 0.0;
};

/// LOAM's line test on the k neighbours of the edge point at p_world.
bool match_edge(const Vec3& p_world, const SubMap& map, const MappingConfig& config,
                Correspondence& c) {
  Neighbourhood n;
  if (!neighbourhood(map.edge_tree(), map.edge(), p_world, config, n)) return false;
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  es.computeDirect(n.covariance);   // closed form: the per-point cost of mapping
  const Vec3 l = es.eigenvalues();  // ascending
  if (l(2) < config.edge_linearity * l(1)) return false;  // not a line
  const Vec3 u = es.eigenvectors().col(2);
  c.P = Mat3::Identity() - u * u.transpose();
  c.point_m = n.mean;
  return true;
}

/// LOAM's plane test: every neighbour close to the plane fitted through them.
bool match_surf(const Vec3& p_world, const SubMap& map, const MappingConfig& config,
                Correspondence& c) {
  Neighbourhood n;
  if (!neighbourhood(map.surf_tree(), map.surf(), p_world, config, n)) return false;
  Eigen::SelfAdjointEigenSolver<Mat3> es;
  es.computeDirect(n.covariance);
  c.normal = es.eigenvectors().col(0);
  c.d = -c.normal.dot(n.mean);
  for (size_t i = 0; i < n.count; ++i)
    if (std::abs(c.normal.dot(n.points[i]) + c.d) > config.max_plane_residual_m) return false;
  return true;
}

/// The correspondences of every feature point at pose T. The KD-tree searches are independent,
/// so they run in parallel; the output keeps the input order whatever the thread count.
template <class Match>
std::vector<Correspondence> find_correspondences(const PointCloud& points_lidar, const Pose& T,
                                                 const SubMap& map, const MappingConfig& config,
                                                 Match match) {
  const auto n = static_cast<std::ptrdiff_t>(points_lidar.size());
  std::vector<Correspondence> all(points_lidar.size());
  std::vector<char> found(points_lidar.size(), 0);
#pragma omp parallel for schedule(dynamic, 64) if (n > 256)
  for (std::ptrdiff_t i = 0; i < n; ++i) {
    const auto k = static_cast<size_t>(i);
    all[k].p_lidar = points_lidar[k];
    found[k] = match(T * points_lidar[k], map, config, all[k]) ? 1 : 0;
  }
  std::vector<Correspondence> out;
  out.reserve(all.size());
  for (size_t k = 0; k < all.size(); ++k)
    if (found[k]) out.push_back(all[k]);
  return out;
}

struct Correspondences {
  std::vector<Correspondence> edge, surf;
  Pose T_world_lidar = Pose::Identity();  ///< the pose they were found at

  /// Re-searching finds the same neighbourhoods while the pose has moved much less than the map
  /// spacing since the last search, so the LM steps near convergence re-use them.
  bool still_valid(const Pose& T, const MappingConfig& config) const {
    const Pose delta = T_world_lidar.inverse() * T;
    return delta.translation().norm() < config.reuse_translation_m &&
           Eigen::AngleAxisd(delta.rotation()).angle() < config.reuse_rotation_rad;
  }
};

Correspondences find_all(const PointCloud& edge_lidar, const PointCloud& surf_lidar, const Pose& T,
                         const SubMap& map, const MappingConfig& config) {
  Correspondences c;
  c.edge = find_correspondences(edge_lidar, T, map, config, match_edge);
  c.surf = find_correspondences(surf_lidar, T, map, config, match_surf);
  c.T_world_lidar = T;
  return c;
}

NormalEquations linearise(const Correspondences& c, const Pose& T, const MappingConfig& config) {
  NormalEquations eq;
  // sqrt on both J and r: the information (J^T J) scales by edge_weight, and the Huber test
  // sees the weighted residual.
  const double edge_scale = std::sqrt(std::max(config.edge_weight, 0.0));
  for (const Correspondence& e : c.edge) {
    const Vec3 pw = T * e.p_lidar;
    eq.add(edge_scale * e.P * point_jacobian(pw, T.translation()),
           edge_scale * e.P * (pw - e.point_m), config.huber_delta_m);
  }
  for (const Correspondence& s : c.surf) {
    const Vec3 pw = T * s.p_lidar;
    Eigen::Matrix<double, 1, 1> r;
    r(0) = s.normal.dot(pw) + s.d;
    eq.add(s.normal.transpose() * point_jacobian(pw, T.translation()), r, config.huber_delta_m);
  }
  eq.num_edge = static_cast<int>(c.edge.size());
  eq.num_surf = static_cast<int>(c.surf.size());
  return eq;
}

/// S of the unit-free parameters z = S^-1 xi: rotations times the matches' RMS lever arm (their
/// distance from the sensor), so a rotation's eigenvalue counts matches' worth of arc length
/// as a translation's counts metres. Raw, a yaw seen only through the bumps of bare ground had
/// eigenvalues of 800-8000 (1000 ground points at ~10 m: r^2 times a tiny horizontal normal)
/// and passed the tests as well observed, while its estimate jumped by 4-10 deg per sweep (the
/// farm's open road); unit-free it is 8-80, weak, like the (x, y) the same bumps give.
Vec6 unit_free_scale(const Correspondences& c) {
  double sum_sq = 0.0;
  for (const Correspondence& e : c.edge) sum_sq += e.p_lidar.squaredNorm();
  for (const Correspondence& s : c.surf) sum_sq += s.p_lidar.squaredNorm();
  const double n = static_cast<double>(c.edge.size() + c.surf.size());
  const double lever_m = n > 0.0 ? std::sqrt(sum_sq / n) : 1.0;
  Vec6 S = Vec6::Ones();
  S.head<3>().setConstant(1.0 / std::max(lever_m, 1e-3));
  return S;
}

/// 1 / (H^-1)_ii from H's eigen-decomposition: the information on parameter i once the others
/// are estimated too (0 when a direction touching it has no information).
double marginal_information(const Eigen::SelfAdjointEigenSolver<Mat6>& es, int i) {
  double variance = 0.0;
  for (int k = 0; k < 6; ++k) {
    const double v2 = es.eigenvectors()(i, k) * es.eigenvectors()(i, k);
    if (v2 < 1e-12) continue;
    if (es.eigenvalues()(k) <= 0.0) return 0.0;
    variance += v2 / es.eigenvalues()(k);
  }
  return variance > 0.0 ? 1.0 / variance : 0.0;
}

/// The update xi of point_jacobian's parameters that takes `from` to `to`.
Vec6 update_between(const Pose& from, const Pose& to) {
  const Eigen::AngleAxisd w(to.linear() * from.linear().transpose());
  Vec6 xi;
  xi << w.angle() * w.axis(), to.translation() - from.translation();
  return xi;
}

/// The update of point_jacobian: R <- exp(w) R, t <- t + v. R is re-orthonormalised: the
/// frozen directions of a degenerate sweep keep a constant-velocity prediction built by
/// composing earlier poses, and without it the rounding error of those products grew
/// geometrically (rotation matrices 1.7 away from orthonormal after 900 open-field sweeps).
Pose apply_update(const Vec6& xi, const Pose& T) {
  Pose out = T;
  const double angle = xi.head<3>().norm();
  const Eigen::Quaterniond q(T.rotation());
  out.linear() = q.normalized().toRotationMatrix();
  if (angle > 0.0)
    out.linear() = Eigen::AngleAxisd(angle, xi.head<3>() / angle).toRotationMatrix() * out.linear();
  out.translation() += xi.tail<3>();
  return out;
}

}  // namespace

SubMap::SubMap(PointCloud edge_world, PointCloud surf_world)
    : edge_(std::move(edge_world)),
      surf_(std::move(surf_world)),
      edge_tree_(std::make_unique<KdTree>(edge_)),
      surf_tree_(std::make_unique<KdTree>(surf_)) {}

std::unique_ptr<SubMap> SubMap::from_keyframes(const std::vector<Keyframe>& keyframes,
                                               const MappingConfig& config) {
  const int last = static_cast<int>(keyframes.size()) - 1;
  const int first = last - std::max(config.submap_keyframes, 1) + 1;
  return std::make_unique<SubMap>(merge_keyframes(keyframes, first, last, KeyframeCloud::kEdge,
                                                  Pose::Identity(), config.keyframes.edge_voxel_m),
                                  merge_keyframes(keyframes, first, last, KeyframeCloud::kSurf,
                                                  Pose::Identity(), config.keyframes.surf_voxel_m));
}

MappingResult match_scan_to_map(const PointCloud& edge_lidar, const PointCloud& surf_lidar,
                                const SubMap& submap, const Pose& T_world_lidar_guess,
                                const MappingConfig& config,
                                const std::optional<Pose>& T_world_lidar_predicted,
                                double prediction_weight) {
  if (config.max_iterations < 1) throw InvalidInput("mapping: max_iterations must be >= 1");
  MappingResult result;
  result.T_world_lidar = T_world_lidar_guess;
  Pose T = T_world_lidar_guess;
  Mat6 projection = Mat6::Identity();  // onto the well-constrained directions
  Mat6 prior = Mat6::Zero();           // information of the prediction, in weak directions
  Correspondences matches;
  for (int it = 0; it < config.max_iterations; ++it) {
    if (it == 0 || !matches.still_valid(T, config))
      matches = find_all(edge_lidar, surf_lidar, T, submap, config);
    NormalEquations eq = linearise(matches, T, config);
    if (eq.num_edge + eq.num_surf < config.min_correspondences) break;
    if (it == 0) {
      // LOAM's degeneracy test (Zhang et al., ICRA 2016): freeze the eigen-directions of the
      // normal equations whose eigenvalue is too small, so they keep the guess instead of
      // drifting along a corridor or an open field.
      // The test runs on the unit-free equations H_z = S H S; the projection and the prior
      // are taken back to xi (P_xi = S P_z S^-1, prior_xi = S^-1 prior_z S^-1).
      const Vec6 S = unit_free_scale(matches);
      const Eigen::SelfAdjointEigenSolver<Mat6> es(S.asDiagonal() * eq.H * S.asDiagonal());
      result.eigenvalues = es.eigenvalues();
      result.heading_information = marginal_information(es, 2);
      projection.setZero();
      for (int i = 0; i < 6; ++i) {
        if (es.eigenvalues()(i) < config.degeneracy_eigenvalue) {
          result.degenerate = true;
          continue;
        }
        const Vec6 v = es.eigenvectors().col(i);
        projection += v * v.transpose();
        if (T_world_lidar_predicted && es.eigenvalues()(i) < config.prior_eigenvalue)
          prior += prediction_weight * (config.prior_eigenvalue - es.eigenvalues()(i)) * v *
                   v.transpose();
      }
      projection = S.asDiagonal() * projection * S.cwiseInverse().asDiagonal();
      prior = S.cwiseInverse().asDiagonal() * prior * S.cwiseInverse().asDiagonal();
      // The frozen directions take the motion model's prediction, not odometry's guess: what
      // the sub-map cannot observe, matching against the previous scan alone (a part of it)
      // cannot either, and on an open field odometry's estimate there is noise from a few
      // spurious edges (simulated farm road: 0.0-0.9 m steps for a true 0.15 m).
      if (result.degenerate && T_world_lidar_predicted) {
        T = apply_update(
            (Mat6::Identity() - projection) * update_between(T, *T_world_lidar_predicted), T);
        result.T_world_lidar = T;
        matches = find_all(edge_lidar, surf_lidar, T, submap, config);
        eq = linearise(matches, T, config);
        if (eq.num_edge + eq.num_surf < config.min_correspondences) break;
      }
    }
    // MAP step with the prior: min |r(x)|^2 + |x - x_pred|^2_prior, so A = H + prior and the
    // gradient gains prior * (x - x_pred), where x_pred - x = update_between(T, prediction).
    Mat6 A = eq.H + prior;
    A.diagonal() += config.lm_damping * eq.H.diagonal();
    Vec6 g = eq.g;
    if (T_world_lidar_predicted) g -= prior * update_between(T, *T_world_lidar_predicted);
    const Vec6 dx = projection * A.ldlt().solve(-g);
    if (!dx.allFinite()) break;
    T = apply_update(dx, T);
    result.T_world_lidar = T;
    result.matched = true;
    result.iterations = it + 1;
    result.num_edge_matches = eq.num_edge;
    result.num_surf_matches = eq.num_surf;
    if (dx.head<3>().norm() < config.convergence_rotation_rad &&
        dx.tail<3>().norm() < config.convergence_translation_m)
      break;
  }
  return result;
}

}  // namespace legofn
