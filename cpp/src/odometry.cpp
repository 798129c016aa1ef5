#include "legofn/odometry.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <utility>

#include "legofn/error.hpp"
#include "legofn/kdtree.hpp"

namespace legofn {

namespace {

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

Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

/// Local parameterisation x = (rx, ry, rz, tx, ty, tz) in the previous scan's frame:
/// T <- exp(x) * T, x restricted to `dofs`. In that frame the ground is close to z = const, so
/// step 2's moves (yaw, tx, ty) leave step 1's ground constraints (roll, pitch, tz) nearly intact.
using Dofs = std::array<int, 3>;
Pose apply_update(const Pose& T, const Dofs& dofs, const Vec3& delta) {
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
                      const OdometryConfig& cfg) {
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
    const Eigen::Array3d keep =
        (eig.eigenvalues().array() >= cfg.degeneracy_eigenvalue_min).cast<double>();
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

}  // namespace

/// A feature cloud of the previous scan with a KD-tree over all points and one per row, for
/// LOAM's rule of taking the second target point from the same or a neighbouring beam.
struct Odometry::Targets {
  PointCloud points;
  std::vector<int> rows;
  KdTree tree;
  int min_row = 0;
  std::vector<PointCloud> by_row;
  std::vector<std::unique_ptr<KdTree>> row_trees;

  /// rows.size() == points.size() (checked by the caller).
  Targets(const PointCloud& pts, const std::vector<int>& r) : points(pts), rows(r), tree(points) {
    if (points.empty()) return;
    const auto [lo, hi] = std::minmax_element(rows.begin(), rows.end());
    min_row = *lo;
    by_row.resize(static_cast<std::size_t>(*hi - *lo + 1));
    for (std::size_t i = 0; i < points.size(); ++i)
      by_row[static_cast<std::size_t>(rows[i] - min_row)].push_back(points[i]);
    // Built once, when this scan's features arrive, and searched by the next update. (Building
    // the row trees with OpenMP was slower on a loaded two-core machine: spinning threads.)
    row_trees.reserve(by_row.size());
    for (const PointCloud& c : by_row) row_trees.push_back(std::make_unique<KdTree>(c));
  }

  /// Nearest point to q in rows [row - gap, row + gap], skipping `row` itself (when
  /// skip_own_row) or the point `self` (when searching the own row). False when none is within
  /// max_sq_m2.
  bool nearest_near_row(const Vec3& q, int row, int gap, bool own_row_only, const Vec3& self,
                        double max_sq_m2, Vec3& found) const {
    double best = max_sq_m2;
    bool ok = false;
    const int from = own_row_only ? row : row - gap, to = own_row_only ? row : row + gap;
    for (int r = from; r <= to; ++r) {
      const int k = r - min_row;
      if (k < 0 || k >= static_cast<int>(row_trees.size()) || (!own_row_only && r == row)) continue;
      std::size_t idx[2];
      double sq[2];
      const std::size_t n = row_trees[static_cast<std::size_t>(k)]->knn(q, 2, idx, sq);
      for (std::size_t i = 0; i < n; ++i) {
        const Vec3& p = by_row[static_cast<std::size_t>(k)][idx[i]];
        if (sq[i] >= best || p == self) continue;
        best = sq[i];
        found = p;
        ok = true;
        break;
      }
    }
    return ok;
  }
};

Odometry::Odometry(const OdometryConfig& config) : config_(config) {}
Odometry::~Odometry() = default;
Odometry::Odometry(Odometry&&) noexcept = default;
Odometry& Odometry::operator=(Odometry&&) noexcept = default;

OdometryResult Odometry::update(const ScanFeatures& features) {
  for (const auto& [points, rows] :
       {std::pair{&features.edge_less_sharp, &features.edge_less_sharp_row},
        std::pair{&features.planar_less_flat, &features.planar_less_flat_row}})
    if (rows->size() != points->size())
      throw InvalidInput("odometry: " + std::to_string(rows->size()) + " feature rows for " +
                         std::to_string(points->size()) + " feature points");
  // This scan's targets are built once, here, and serve the next update.
  auto edges = std::make_unique<Targets>(features.edge_less_sharp, features.edge_less_sharp_row);
  auto planes = std::make_unique<Targets>(features.planar_less_flat, features.planar_less_flat_row);
  OdometryResult result;
  if (!edges_) {
    edges_ = std::move(edges);
    planes_ = std::move(planes);
    return result;
  }
  const double max_sq =
      config_.max_correspondence_distance_m * config_.max_correspondence_distance_m;
  const int gap = config_.max_row_gap;
  const double min_normal_z = std::cos(config_.max_ground_tilt_rad);

  auto plane_matches = [&](const Pose& T) {
    const auto& queries = features.planar_flat;
    std::vector<PlaneMatch> out;
    out.reserve(queries.size());
    for (const Vec3& q : queries) {
      const Vec3 p = T * q;
      std::size_t j;
      double sq;
      if (!planes_->tree.nearest(p, j, sq) || sq > max_sq) continue;
      const Vec3& a = planes_->points[j];
      const int row = planes_->rows[j];
      Vec3 b, c;
      if (!planes_->nearest_near_row(p, row, gap, true, a, max_sq, b) ||
          !planes_->nearest_near_row(p, row, gap, false, a, max_sq, c))
        continue;
      const Vec3 normal = (b - a).cross(c - a);
      // Nearly collinear triples give no reliable normal.
      if (normal.norm() < 0.1 * (b - a).norm() * (c - a).norm()) continue;
      const Vec3 unit = normal.normalized();
      // Ground queries must meet ground-like planes, not the flank of a trunk near its foot.
      if (std::abs(unit.z()) < min_normal_z) continue;
      out.push_back({q, unit, -unit.dot(a)});
    }
    return out;
  };
  auto line_matches = [&](const Pose& T) {
    const auto& queries = features.edge_sharp;
    std::vector<LineMatch> out;
    out.reserve(queries.size());
    for (const Vec3& q : queries) {
      const Vec3 p = T * q;
      std::size_t j;
      double sq;
      if (!edges_->tree.nearest(p, j, sq) || sq > max_sq) continue;
      const Vec3& a = edges_->points[j];
      Vec3 b;
      if (!edges_->nearest_near_row(p, edges_->rows[j], gap, false, a, max_sq, b)) continue;
      if ((b - a).norm() < 1e-3) continue;
      out.push_back({q, a, (b - a).normalized()});
    }
    return out;
  };

  Pose T = config_.constant_velocity_prior ? last_motion_ : Pose::Identity();
  // Step 1: ground planes fix (roll, pitch, tz); step 2: edges fix (yaw, tx, ty). When the
  // ground is tilted in the previous frame the two couple slightly, so the pair is repeated
  // while step 2 still moves the estimate.
  for (int round = 0; round < config_.max_rounds; ++round) {
    const Pose T_before = T;
    const StepResult ground = solve_step<PlaneMatch>(T, {0, 1, 5}, plane_matches, config_);
    const StepResult edge = solve_step<LineMatch>(T, {2, 3, 4}, line_matches, config_);
    result.degenerate = ground.degenerate || edge.degenerate;
    result.iterations += ground.iterations + edge.iterations;
    result.num_planar_correspondences = ground.matches;
    result.num_edge_correspondences = edge.matches;
    const Pose D = T_before.inverse() * T;
    if (D.translation().norm() < config_.round_translation_m &&
        Eigen::AngleAxisd(D.linear()).angle() < config_.round_rotation_rad)
      break;
  }
  result.T_prev_curr = T;
  last_motion_ = T;
  T_odom_lidar_ = T_odom_lidar_ * T;
  edges_ = std::move(edges);
  planes_ = std::move(planes);
  return result;
}

}  // namespace legofn
