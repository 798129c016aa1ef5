#include "legofn/odometry/odometry.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>

#include "legofn/core/error.hpp"
#include "legofn/util/kdtree.hpp"
#include "odometry/solver.hpp"
#include "util/parallel.hpp"

namespace legofn {

using namespace odometry_detail;  // the matches and solve_step (odometry_solver.hpp)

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
      // Bounded by the best so far: the same candidates as the two nearest filtered by it.
      const std::size_t n = row_trees[static_cast<std::size_t>(k)]->knn_within(q, 2, best, idx, sq);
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

OdometryResult Odometry::update(const ScanFeatures& features,
                                const std::optional<Pose>& T_prev_curr_guess) {
  for (const auto& [points, rows] :
       {std::pair{&features.edge_less_sharp, &features.edge_less_sharp_row},
        std::pair{&features.planar_less_flat, &features.planar_less_flat_row}})
    if (rows->size() != points->size())
      throw InvalidInput("odometry: " + std::to_string(rows->size()) + " feature rows for " +
                         std::to_string(points->size()) + " feature points");
  // This scan's targets are built once, here, and serve the next update: on another thread,
  // while this update matches against the previous scan's (the two do not depend on each other).
  using TargetPair = std::pair<std::unique_ptr<Targets>, std::unique_ptr<Targets>>;
  auto next_targets = detail::run_beside([&features] {
    return TargetPair{
        std::make_unique<Targets>(features.edge_less_sharp, features.edge_less_sharp_row),
        std::make_unique<Targets>(features.planar_less_flat, features.planar_less_flat_row)};
  });
  OdometryResult result;
  if (!edges_) {
    std::tie(edges_, planes_) = next_targets.get();
    return result;
  }
  const double max_sq =
      config_.max_correspondence_distance_m * config_.max_correspondence_distance_m;
  const double max_sq_inclusive = std::nextafter(max_sq, HUGE_VAL);  // a bounded search
  const int gap = config_.max_row_gap;
  const double min_normal_z = std::cos(config_.max_ground_tilt_rad);

  // Each query's match is independent of the others: the searches run in parallel, each
  // query's result in its own slot, and the matches keep the query order whatever the thread
  // count (the same sums, so the same estimate).
  auto gather = [](const PointCloud& queries, auto&& match_one) {
    using Match = typename std::decay_t<decltype(match_one(Vec3(), std::declval<bool&>()))>;
    const auto n = static_cast<std::ptrdiff_t>(queries.size());
    std::vector<Match> all(queries.size());
    std::vector<char> found(queries.size(), 0);
#pragma omp parallel for schedule(dynamic, 64) if (n > 128)
    for (std::ptrdiff_t i = 0; i < n; ++i) {
      bool ok = false;
      all[static_cast<std::size_t>(i)] = match_one(queries[static_cast<std::size_t>(i)], ok);
      found[static_cast<std::size_t>(i)] = ok ? 1 : 0;
    }
    std::vector<Match> out;
    out.reserve(all.size());
    for (std::size_t i = 0; i < all.size(); ++i)
      if (found[i]) out.push_back(all[i]);
    return out;
  };
  auto plane_matches = [&](const Pose& T) {
    return gather(features.planar_flat, [&](const Vec3& q, bool& ok) {
      PlaneMatch m{q, Vec3::Zero(), 0.0};
      const Vec3 p = T * q;
      std::size_t j;
      double sq;
      if (planes_->tree.knn_within(p, 1, max_sq_inclusive, &j, &sq) != 1) return m;
      const Vec3& a = planes_->points[j];
      const int row = planes_->rows[j];
      Vec3 b = Vec3::Zero(), c = Vec3::Zero();  // zero: GCC 12 -Wmaybe-uninitialized
      if (!planes_->nearest_near_row(p, row, gap, true, a, max_sq, b) ||
          !planes_->nearest_near_row(p, row, gap, false, a, max_sq, c))
        return m;
      const Vec3 normal = (b - a).cross(c - a);
      // Nearly collinear triples give no reliable normal.
      if (normal.norm() < 0.1 * (b - a).norm() * (c - a).norm()) return m;
      const Vec3 unit = normal.normalized();
      // Ground queries must meet ground-like planes, not the flank of a trunk near its foot.
      if (std::abs(unit.z()) < min_normal_z) return m;
      m.n = unit;
      m.d = -unit.dot(a);
      ok = true;
      return m;
    });
  };
  auto line_matches = [&](const Pose& T) {
    return gather(features.edge_sharp, [&](const Vec3& q, bool& ok) {
      LineMatch m{q, Vec3::Zero(), Vec3::Zero()};
      const Vec3 p = T * q;
      std::size_t j;
      double sq;
      if (edges_->tree.knn_within(p, 1, max_sq_inclusive, &j, &sq) != 1) return m;
      const Vec3& a = edges_->points[j];
      Vec3 b = Vec3::Zero();
      if (!edges_->nearest_near_row(p, edges_->rows[j], gap, false, a, max_sq, b)) return m;
      if ((b - a).norm() < 1e-3) return m;
      m.a = a;
      m.u = (b - a).normalized();
      ok = true;
      return m;
    });
  };

  Pose T = T_prev_curr_guess                 ? *T_prev_curr_guess
           : config_.constant_velocity_prior ? last_motion_
                                             : Pose::Identity();
  // Step 1: ground planes fix (roll, pitch, tz); step 2: edges fix (yaw, tx, ty). When the
  // ground is tilted in the previous frame the two couple slightly, so the pair is repeated
  // while step 2 still moves the estimate.
  for (int round = 0; round < config_.max_rounds; ++round) {
    const Pose T_before = T;
    const StepResult ground = solve_step<PlaneMatch>(T, {0, 1, 5}, plane_matches, config_,
                                                     config_.degeneracy_eigenvalue_min);
    const StepResult edge = solve_step<LineMatch>(T, {2, 3, 4}, line_matches, config_,
                                                  config_.edge_degeneracy_eigenvalue_min);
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
  std::tie(edges_, planes_) = next_targets.get();
  return result;
}

}  // namespace legofn
