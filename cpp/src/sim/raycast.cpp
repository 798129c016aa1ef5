// Ray casting of one simulated LiDAR sweep against a height-grid ground and primitives.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "legofn/core/error.hpp"
#include "legofn/core/types.hpp"
#include "legofn/sim/height_field.hpp"
#include "legofn/sim/raycast.hpp"
#include "sim/foliage.hpp"

namespace legofn::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

struct Hit {
  double t = kInf;
  Vec3 normal = Vec3::UnitZ();
  bool leaf = false;
};

Hit intersect(const PrimitiveSet& s, Eigen::Index i, const Vec3& o, const Vec3& d,
              const CastOptions& opt, std::uint64_t key) {
  Hit h;
  const Vec3 c = s.center.row(i).transpose(), size = s.size.row(i).transpose();
  if (s.shape == Shape::kCylinder) {
    const double ox = o.x() - c.x(), oy = o.y() - c.y();
    const double a = d.x() * d.x() + d.y() * d.y(), b = ox * d.x() + oy * d.y();
    const double cc = ox * ox + oy * oy - size.x() * size.x();
    const double disc = b * b - a * cc;
    if (a < 1e-12 || cc <= 0 || disc <= 0) return h;
    const double t = (-b - std::sqrt(disc)) / a;
    const double z = o.z() + t * d.z();
    if (t <= 0 || z < c.z() || z > c.z() + size.z()) return h;
    h.t = t;
    h.normal = Vec3(ox + t * d.x(), oy + t * d.y(), 0.0);
    return h;
  }
  const double cy = std::cos(s.yaw_rad(i)), sy = std::sin(s.yaw_rad(i));
  const Vec3 rel = o - c;
  const Vec3 lo(cy * rel.x() + sy * rel.y(), -sy * rel.x() + cy * rel.y(), rel.z());
  const Vec3 ld(cy * d.x() + sy * d.y(), -sy * d.x() + cy * d.y(), d.z());
  auto to_world = [&](const Vec3& n) {
    return Vec3(cy * n.x() - sy * n.y(), sy * n.x() + cy * n.y(), n.z());
  };
  if (s.shape == Shape::kBox) {
    double tmin = -kInf, tmax = kInf;
    int axis = 0;
    for (int k = 0; k < 3; ++k) {
      const double inv = 1.0 / (std::abs(ld[k]) > 1e-12 ? ld[k] : 1e-12);
      const double t1 = (-size[k] - lo[k]) * inv, t2 = (size[k] - lo[k]) * inv;
      if (std::min(t1, t2) > tmin) {
        tmin = std::min(t1, t2);
        axis = k;
      }
      tmax = std::min(tmax, std::max(t1, t2));
    }
    if (tmin <= 0 || tmax < tmin) return h;
    Vec3 n = Vec3::Zero();
    n[axis] = ld[axis] > 0 ? -1.0 : 1.0;
    h.t = tmin;
    h.normal = to_world(n);
    return h;
  }
  const Vec3 uo = lo.cwiseQuotient(size), ud = ld.cwiseQuotient(size);
  const double a = ud.squaredNorm(), b = uo.dot(ud), cc = uo.squaredNorm() - 1.0;
  const double disc = b * b - a * cc;
  if (disc <= 0) return h;
  const double t_in = (-b - std::sqrt(disc)) / a, t_out = (-b + std::sqrt(disc)) / a;
  const double density = s.density_per_m(i);
  if (opt.porous_foliage && density > 0) {
    // Beer-Lambert foliage of fixed leaves (sim/foliage.hpp): a beam stops at the first leaf
    // on its way through the crown, or passes; another beam, or a later sweep from elsewhere,
    // meets the same leaves where it crosses them, as on a real tree.
    const detail::LeafHit leaf = detail::firstLeaf(lo, ld, t_in, t_out, density, key);
    if (!leaf.hit) return h;
    h.t = leaf.t;
    h.normal = to_world(leaf.normal);
    h.leaf = true;
    return h;
  }
  if (t_in <= 0) return h;
  h.t = t_in;
  h.normal = to_world((uo + t_in * ud).cwiseQuotient(size));
  return h;
}

/// The range-image window (rows, columns) where a primitive can appear, and the least range
/// at which it can be hit.
struct Window {
  Eigen::Index row0 = 0, row1 = 0, col0 = 0, ncols = 0;
  double near_m = 0.0;
};

void check(bool ok, const std::string& what) {
  if (!ok) throw InvalidInput("sim::castSweep: " + what);
}

}  // namespace

CastResult castSweep(const std::vector<PrimitiveSet>& sets, const HeightGrid& ground,
                     const Sweep& sweep, const CastOptions& options) {
  const Eigen::Index rows = sweep.elevation_rad.size(), cols = sweep.azimuth_rad.size();
  check(rows > 0 && cols > 1, "empty sweep");
  check(sweep.origins.rows() == cols && sweep.rotations.rows() == cols,
        "origins and rotations need one row per column");
  check(ground.heights_m.rows() >= 2 && ground.heights_m.cols() >= 2 && ground.cell_m > 0,
        "ground grid needs at least 2 x 2 nodes and a positive cell size");
  for (const auto& s : sets)
    check(s.size.rows() == s.center.rows() && s.yaw_rad.size() == s.center.rows() &&
              s.density_per_m.size() == s.center.rows(),
          "primitive arrays of different lengths");
  const HeightField g(ground);
  const Eigen::Index n = rows * cols;
  CastResult out;
  out.range_m = Eigen::VectorXd::Constant(n, kInf);
  out.set = Eigen::VectorXi::Constant(n, CastResult::kNothing);
  out.index = Eigen::VectorXi::Constant(n, -1);
  out.cos_incidence = Eigen::VectorXd::Ones(n);
  out.foliage = Eigen::VectorXi::Zero(n);
  std::vector<Vec3> dirs(static_cast<size_t>(n)), normals(static_cast<size_t>(n), Vec3::UnitZ());
  auto origin = [&](Eigen::Index col) { return Vec3(sweep.origins.row(col).transpose()); };
  for (Eigen::Index c = 0; c < cols; ++c) {
    const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> r(
        sweep.rotations.row(c).data());
    for (Eigen::Index k = 0; k < rows; ++k) {
      const double el = sweep.elevation_rad(k), az = sweep.azimuth_rad(c);
      const Eigen::Index ray = k * cols + c;
      dirs[static_cast<size_t>(ray)] =
          r * Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      const double t = g.intersect(origin(c), dirs[static_cast<size_t>(ray)], sweep.max_range_m);
      if (std::isfinite(t)) {
        out.range_m(ray) = t;
        out.set(ray) = CastResult::kGround;
        const Vec3 p = origin(c) + t * dirs[static_cast<size_t>(ray)];
        normals[static_cast<size_t>(ray)] = g.normal(p.x(), p.y());
      }
    }
  }
  // Culling pads: the sensor's tilt, its yaw change and its travel during the sweep.
  const Eigen::Index mid = cols / 2;
  const Vec3 o_mid = origin(mid);
  const double yaw_mid = std::atan2(sweep.rotations(mid, 3), sweep.rotations(mid, 0));
  const double tilt = std::acos(std::clamp(sweep.rotations.col(8).minCoeff(), -1.0, 1.0)) + 0.01;
  double yaw_change = std::abs(
      std::remainder(std::atan2(sweep.rotations(cols - 1, 3), sweep.rotations(cols - 1, 0)) -
                         std::atan2(sweep.rotations(0, 3), sweep.rotations(0, 0)),
                     2 * kPi));
  yaw_change += 0.01;
  const double travel = (origin(cols - 1) - origin(0)).norm();
  const double max_el = sweep.elevation_rad.cwiseAbs().maxCoeff();
  const double step = 2 * kPi / static_cast<double>(cols);
  const double az0 = sweep.azimuth_rad(0);
  struct Item {
    size_t set;
    Eigen::Index prim;
    Window w;
  };
  std::vector<Item> items;
  for (size_t si = 0; si < sets.size(); ++si) {
    const PrimitiveSet& s = sets[si];
    for (Eigen::Index i = 0; i < s.center.rows(); ++i) {
      const bool cyl = s.shape == Shape::kCylinder;
      const double r_xy = (s.shape == Shape::kBox ? std::hypot(s.size(i, 0), s.size(i, 1))
                                                  : std::max(s.size(i, 0), s.size(i, 1))) +
                          travel + 0.05;
      const double z_lo = cyl ? s.center(i, 2) : s.center(i, 2) - s.size(i, 2);
      const double z_hi = cyl ? s.center(i, 2) + s.size(i, 2) : s.center(i, 2) + s.size(i, 2);
      const double vx = s.center(i, 0) - o_mid.x(), vy = s.center(i, 1) - o_mid.y();
      const double dist = std::hypot(vx, vy);
      if (dist - r_xy > sweep.max_range_m) continue;
      const bool near = dist <= r_xy + 1e-3;
      double half = near ? kPi : std::asin(std::min(r_xy / dist, 1.0));
      half += yaw_change + tilt * (1 + std::tan(max_el));
      const double d_near = std::max(dist - r_xy, 0.05), d_far = dist + r_xy;
      const double zl = z_lo - o_mid.z() - travel, zh = z_hi - o_mid.z() + travel;
      const double el_lo = std::atan2(zl, zl < 0 ? d_near : d_far) - tilt;
      const double el_hi = std::atan2(zh, zh > 0 ? d_near : d_far) + tilt;
      Window w;
      const auto* e = sweep.elevation_rad.data();
      w.row0 = std::lower_bound(e, e + rows, el_lo) - e;
      w.row1 = std::upper_bound(e, e + rows, el_hi) - e;
      if (w.row1 <= w.row0) continue;
      const double az = std::atan2(vy, vx) - yaw_mid;
      if (half >= kPi) {
        w.ncols = cols;
      } else {
        w.col0 = static_cast<Eigen::Index>(std::floor((az0 - (az + half)) / step));
        w.ncols =
            std::min<Eigen::Index>(static_cast<Eigen::Index>(std::ceil(2 * half / step)) + 2, cols);
      }
      w.near_m = std::max(dist - r_xy, 0.0);
      items.push_back({si, i, w});
    }
  }
  // Nearest first, so that rays already stopped in front of a primitive skip it.
  std::stable_sort(items.begin(), items.end(),
                   [](const Item& a, const Item& b) { return a.w.near_m < b.w.near_m; });
  for (const Item& it : items) {
    const PrimitiveSet& s = sets[it.set];
    for (Eigen::Index k = it.w.row0; k < it.w.row1; ++k) {
      for (Eigen::Index j = 0; j < it.w.ncols; ++j) {
        const Eigen::Index c = ((it.w.col0 + j) % cols + cols) % cols;
        const Eigen::Index ray = k * cols + c;
        if (out.range_m(ray) <= it.w.near_m) continue;
        const std::uint64_t key = options.seed * 0x100000001B3ull ^
                                  (static_cast<std::uint64_t>(it.set) << 40) ^
                                  static_cast<std::uint64_t>(it.prim);
        const Hit h =
            intersect(s, it.prim, origin(c), dirs[static_cast<size_t>(ray)], options, key);
        if (h.t < out.range_m(ray) && h.t >= 0.5 * sweep.min_range_m) {
          out.range_m(ray) = h.t;
          out.set(ray) = static_cast<int>(it.set);
          out.index(ray) = static_cast<int>(it.prim);
          out.foliage(ray) = h.leaf ? 1 : 0;
          normals[static_cast<size_t>(ray)] = h.normal;
        }
      }
    }
  }
  for (Eigen::Index ray = 0; ray < n; ++ray) {
    const Vec3& nr = normals[static_cast<size_t>(ray)];
    const double len = nr.norm();
    out.cos_incidence(ray) =
        len > 1e-12 ? std::abs(nr.dot(dirs[static_cast<size_t>(ray)])) / len : 1.0;
  }
  return out;
}

}  // namespace legofn::sim
