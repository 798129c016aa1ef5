#include "legofn/loop/agreement.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "util/format.hpp"

namespace legofn {
namespace {

using Vec2 = Eigen::Vector2d;
constexpr double kDeg = 180.0 / M_PI;

using detail::format;

double cross(const Vec2& o, const Vec2& a, const Vec2& b) {
  return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
}

double segment_distance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

/// Distance from p to the convex hull of `points` (0 inside). Andrew's monotone chain.
double hull_distance(std::vector<Vec2> points, const Vec2& p) {
  std::sort(points.begin(), points.end(), [](const Vec2& a, const Vec2& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  std::vector<Vec2> hull(2 * points.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {  // lower hull
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], points[i]) <= 0.0) --k;
    hull[k++] = points[i];
  }
  for (std::size_t i = points.size() - 1, lower = k + 1; i-- > 0;) {  // upper hull
    while (k >= lower && cross(hull[k - 2], hull[k - 1], points[i]) <= 0.0) --k;
    hull[k++] = points[i];
  }
  hull.resize(k > 1 ? k - 1 : k);  // counter-clockwise, last point repeats the first
  if (hull.size() == 1) return (p - hull[0]).norm();
  bool inside = hull.size() >= 3;
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Vec2& a = hull[i];
    const Vec2& b = hull[(i + 1) % hull.size()];
    if (cross(a, b, p) < 0.0) inside = false;
    d = std::min(d, segment_distance(p, a, b));
  }
  return inside ? 0.0 : d;
}

}  // namespace

double travelled_m(const std::vector<Keyframe>& keyframes, int from, int to) {
  double sum = 0.0;
  for (int i = std::min(from, to); i < std::max(from, to); ++i)
    sum += (keyframes[static_cast<size_t>(i + 1)].T_world_lidar.translation() -
            keyframes[static_cast<size_t>(i)].T_world_lidar.translation())
               .norm();
  return sum;
}

LoopAgreement agreement_with_odometry(const std::vector<Keyframe>& keyframes, int match, int query,
                                      const Pose& T_match_query, const LoopConfig& config) {
  LoopAgreement out;
  const Pose& T_world_query = keyframes[static_cast<size_t>(query)].T_world_lidar;
  const Pose T_world_query_loop =
      keyframes[static_cast<size_t>(match)].T_world_lidar * T_match_query;
  const Vec3 c = T_world_query_loop.translation() - T_world_query.translation();
  const Mat3 R_c = T_world_query_loop.linear() * T_world_query.linear().transpose();
  const double dpsi = std::atan2(R_c(1, 0), R_c(0, 0));
  // step(i): travelled from keyframe i to i + 1, for i in [match, query).
  std::vector<double> steps;
  for (int i = match; i < query; ++i) steps.push_back(travelled_m(keyframes, i, i + 1));
  const auto step = [&](int i) { return steps[static_cast<size_t>(i - match)]; };
  double observed = 0.0, weak = 0.0;  // travelled among structure / through heading-weak ones
  for (int i = match; i < query; ++i)
    (keyframes[static_cast<size_t>(i + 1)].heading_weak ? weak : observed) += step(i);
  const double travelled = observed + weak;
  const double allowed_m = config.agreement_allowance_m + config.agreement_drift_ratio * observed +
                           config.agreement_weak_drift_ratio * weak;
  const double allowed_rad =
      config.heading_allowance_rad + config.heading_drift_rad_per_m * travelled;
  if (c.norm() <= allowed_m && std::abs(dpsi) <= allowed_rad) {
    out.agrees = true;
    out.reason = format("correction %.2f m <= %.2f m", c.norm(), allowed_m) +
                 format(", heading %.2f deg <= %.2f", std::abs(dpsi) * kDeg, allowed_rad * kDeg);
    return out;
  }
  out.reason =
      "disagrees with odometry: " +
      (c.norm() > allowed_m ? format("correction %.2f m > allowed %.2f m", c.norm(), allowed_m)
                            : format("heading correction %.1f deg > allowed %.1f deg",
                                     std::abs(dpsi) * kDeg, allowed_rad * kDeg));
  if (config.heading_pivot_radius_m <= 0.0 || std::abs(dpsi) <= config.heading_allowance_rad)
    return out;

  // The pivot: rotating the trajectory after it by dpsi moves the query by c. A heading lost in
  // pieces along a stretch (a bare road, then its corner) composes to a rotation about a point
  // in the stretch's convex hull, so each stretch of consecutive heading-weak keyframes is
  // tested as a hull. Drift from the stretch's start on moves p* by drift / |2 sin(dpsi / 2)|.
  const Eigen::Matrix2d A =
      Eigen::Rotation2Dd(dpsi).toRotationMatrix() - Eigen::Matrix2d::Identity();
  const Vec2 p_star = T_world_query.translation().head<2>() - A.inverse() * c.head<2>();
  const double lever = 2.0 * std::abs(std::sin(dpsi / 2.0));
  auto position = [&](int k) -> Vec2 {
    return keyframes[static_cast<size_t>(k)].T_world_lidar.translation().head<2>();
  };
  double best_slack = std::numeric_limits<double>::infinity(), best_d = best_slack;
  std::vector<int> best;
  std::vector<int> stretch;  // newest first
  double since = 0.0;        // travelled from keyframe k to the query
  for (int k = query; k > match; --k) {
    const Keyframe& kf = keyframes[static_cast<size_t>(k)];
    if (k < query) since += step(k);
    if (kf.heading_weak) stretch.push_back(k);
    if ((kf.heading_weak && k > match + 1) || stretch.empty()) continue;
    // A stretch ends (its oldest keyframe is stretch.back(), `since` covers it when k is in it).
    std::vector<Vec2> points;
    for (const int s : stretch) points.push_back(position(s));
    const double d = hull_distance(points, p_star);
    const double since_start = kf.heading_weak ? since : since - step(k);
    const double slack = d - (config.agreement_allowance_m +
                              config.agreement_weak_drift_ratio * since_start / lever +
                              config.heading_pivot_radius_m);
    if (slack < best_slack) best_slack = slack, best_d = d, best = stretch;
    stretch.clear();
  }
  if (best_slack > 0.0) {
    out.reason += std::isfinite(best_d)
                      ? format(
                            "; the nearest heading-weak stretch is %.1f m from the pivot it "
                            "needs",
                            best_d)
                      : std::string("; no heading-weak keyframe since the match");
    return out;
  }
  // The turn is where the stretch passes nearest the pivot: its keyframes within
  // heading_pivot_radius_m of that closest approach take the correction.
  double nearest = std::numeric_limits<double>::infinity();
  for (const int k : best) nearest = std::min(nearest, (position(k) - p_star).norm());
  for (auto it = best.rbegin(); it != best.rend(); ++it)
    if ((position(*it) - p_star).norm() <= nearest + config.heading_pivot_radius_m)
      out.released.push_back(*it);
  out.agrees = true;
  out.reason =
      format("heading %.1f deg lost in an unseen turn near scan %.0f", dpsi * kDeg,
             static_cast<double>(keyframes[static_cast<size_t>(out.released.front())].scan_index)) +
      format(" (%.0f keyframes released", static_cast<double>(out.released.size())) +
      format("; pivot %.1f m from the stretch; correction %.1f m)", best_d, c.norm());
  return out;
}

}  // namespace legofn
