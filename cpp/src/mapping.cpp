#include "legofn/mapping.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>

#include "legofn/error.hpp"

namespace legofn {
namespace {

using Mat36 = Eigen::Matrix<double, 3, 6>;

Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

/// d(p_world)/d(xi) for the left perturbation T <- exp(xi) T, xi = (rotation, translation).
Mat36 point_jacobian(const Vec3& p_world) {
  Mat36 J;
  J << -skew(p_world), Mat3::Identity();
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
  n.count = tree.knn(q, k, idx.data(), sq.data());
  const double max_sq = config.max_neighbor_distance_m * config.max_neighbor_distance_m;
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

void add_edge_residuals(const PointCloud& edge_lidar, const Pose& T, const SubMap& map,
                        const MappingConfig& config, NormalEquations& eq) {
  Neighbourhood n;
  for (const Vec3& p : edge_lidar) {
    const Vec3 pw = T * p;
    if (!neighbourhood(map.edge_tree(), map.edge(), pw, config, n)) continue;
    Eigen::SelfAdjointEigenSolver<Mat3> es;
    es.computeDirect(n.covariance);   // closed form: the per-point cost of mapping
    const Vec3 l = es.eigenvalues();  // ascending
    if (l(2) < config.edge_linearity * l(1)) continue;  // not a line
    const Vec3 u = es.eigenvectors().col(2);
    const Mat3 P = Mat3::Identity() - u * u.transpose();  // removes the along-line component
    const Vec3 r = P * (pw - n.mean);
    eq.add(P * point_jacobian(pw), r, config.huber_delta_m);
    ++eq.num_edge;
  }
}

void add_surf_residuals(const PointCloud& surf_lidar, const Pose& T, const SubMap& map,
                        const MappingConfig& config, NormalEquations& eq) {
  Neighbourhood n;
  for (const Vec3& p : surf_lidar) {
    const Vec3 pw = T * p;
    if (!neighbourhood(map.surf_tree(), map.surf(), pw, config, n)) continue;
    Eigen::SelfAdjointEigenSolver<Mat3> es;
    es.computeDirect(n.covariance);
    const Vec3 normal = es.eigenvectors().col(0);
    const double d = -normal.dot(n.mean);
    bool planar = true;
    for (size_t i = 0; i < n.count && planar; ++i)
      planar = std::abs(normal.dot(n.points[i]) + d) <= config.max_plane_residual_m;
    if (!planar) continue;
    Eigen::Matrix<double, 1, 1> r;
    r(0) = normal.dot(pw) + d;
    eq.add(normal.transpose() * point_jacobian(pw), r, config.huber_delta_m);
    ++eq.num_surf;
  }
}

Pose exp_left(const Vec6& xi, const Pose& T) {
  Pose dT = Pose::Identity();
  const double angle = xi.head<3>().norm();
  if (angle > 0.0) dT.linear() = Eigen::AngleAxisd(angle, xi.head<3>() / angle).toRotationMatrix();
  dT.translation() = xi.tail<3>();
  return dT * T;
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
                                const MappingConfig& config) {
  if (config.max_iterations < 1) throw InvalidInput("mapping: max_iterations must be >= 1");
  MappingResult result;
  result.T_world_lidar = T_world_lidar_guess;
  Pose T = T_world_lidar_guess;
  Mat6 projection = Mat6::Identity();  // onto the well-constrained directions
  for (int it = 0; it < config.max_iterations; ++it) {
    NormalEquations eq;
    add_edge_residuals(edge_lidar, T, submap, config, eq);
    add_surf_residuals(surf_lidar, T, submap, config, eq);
    if (eq.num_edge + eq.num_surf < config.min_correspondences) break;
    if (it == 0) {
      // LOAM's degeneracy test (Zhang et al., ICRA 2016): freeze the eigen-directions of the
      // normal equations whose eigenvalue is too small, so they keep the guess instead of
      // drifting along a corridor or an open field.
      const Eigen::SelfAdjointEigenSolver<Mat6> es(eq.H);
      result.eigenvalues = es.eigenvalues();
      projection.setZero();
      for (int i = 0; i < 6; ++i) {
        if (es.eigenvalues()(i) < config.degeneracy_eigenvalue) {
          result.degenerate = true;
          continue;
        }
        projection += es.eigenvectors().col(i) * es.eigenvectors().col(i).transpose();
      }
    }
    Mat6 A = eq.H;
    A.diagonal() += config.lm_damping * eq.H.diagonal();
    const Vec6 dx = projection * A.ldlt().solve(-eq.g);
    if (!dx.allFinite()) break;
    T = exp_left(dx, T);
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
