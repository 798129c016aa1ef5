// Ground of the simulator: bilinear height grid and ray intersection.
#include <algorithm>
#include <cmath>
#include <limits>

#include "legofn/sim/height_field.hpp"

namespace legofn::sim {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMarchSamples = 10;
}  // namespace

HeightField::HeightField(const HeightGrid& g) : g_(g) {
  min_m_ = g.heights_m.minCoeff();
  max_m_ = g.heights_m.maxCoeff();
  const auto& h = g.heights_m;
  const double sx = (h.bottomRows(h.rows() - 1) - h.topRows(h.rows() - 1)).cwiseAbs().maxCoeff();
  const double sy = (h.rightCols(h.cols() - 1) - h.leftCols(h.cols() - 1)).cwiseAbs().maxCoeff();
  max_slope_ = std::hypot(sx, sy) / g.cell_m;
}

double HeightField::height(double x, double y, double* dhdx, double* dhdy) const {
  const auto nx = g_.heights_m.rows(), ny = g_.heights_m.cols();
  const double u = std::clamp((x - g_.origin_x_m) / g_.cell_m, 0.0, nx - 1.000001);
  const double v = std::clamp((y - g_.origin_y_m) / g_.cell_m, 0.0, ny - 1.000001);
  const auto i = static_cast<Eigen::Index>(u), j = static_cast<Eigen::Index>(v);
  const double fu = u - i, fv = v - j;
  const double a = g_.heights_m(i, j), b = g_.heights_m(i + 1, j) - a;
  const double c = g_.heights_m(i, j + 1) - a;
  const double d = g_.heights_m(i + 1, j + 1) - g_.heights_m(i + 1, j) - c;
  if (dhdx) *dhdx = (b + d * fv) / g_.cell_m;
  if (dhdy) *dhdy = (c + d * fu) / g_.cell_m;
  return a + b * fu + (c + d * fu) * fv;
}

/// Height of the ray above the ground at range r.
double HeightField::above(const Vec3& o, const Vec3& d, double r) const {
  const Vec3 p = o + r * d;
  return p.z() - height(p.x(), p.y());
}

/// First crossing: the ray can only meet the ground between the ranges where it passes the
/// highest and the lowest grid height; march that bracket, refine by false position
/// (Illinois), polish with Newton steps kept inside the bracket.
double HeightField::intersect(const Vec3& o, const Vec3& d, double max_range_m) const {
  // Global bounds: the ray passes the highest grid height at r_a and the lowest at r_b.
  const double hi = max_m_ + 1e-3, lo = min_m_ - 1e-3;
  const bool down = d.z() < -1e-9;
  double r_a = (o.z() > hi && down) ? (o.z() - hi) / -d.z() : (o.z() > hi ? kInf : 0.0);
  double r_b = std::min(down ? (o.z() - lo) / -d.z() : max_range_m, max_range_m);
  // Local bounds: within range r the ground stays within h0 +- s r of the height h0 under the
  // sensor (s = steepest slope), which brackets the crossing much more tightly.
  const double above0 = o.z() - height(o.x(), o.y());
  if (above0 > 0) {
    const double s = max_slope_ * std::hypot(d.x(), d.y());
    if (-d.z() + s <= 0) return kInf;  // climbs faster than any slope
    r_a = std::max(r_a, above0 / (-d.z() + s));
    if (-d.z() - s > 0) r_b = std::min(r_b, above0 / (-d.z() - s) + 1e-6);
  }
  if (!(r_a < r_b)) return kInf;
  const int samples =
      std::clamp(static_cast<int>(std::ceil((r_b - r_a) / 2.0)) + 1, 2, kMarchSamples);
  double a = r_a, fa = above(o, d, a);
  if (fa < 0) return kInf;
  double b = a, fb = fa;
  for (int k = 1; k < samples && fb >= 0; ++k) {
    a = b;
    fa = fb;
    b = r_a + (r_b - r_a) * k / (samples - 1);
    fb = above(o, d, b);
  }
  if (fb >= 0) return kInf;
  const double lo_r = a, hi_r = b;
  for (int it = 0; it < 5; ++it) {
    const double c = b - fb * (b - a) / (fb != fa ? fb - fa : 1e-12);
    const double fc = above(o, d, c);
    if (fc * fb < 0) {
      a = b;
      fa = fb;
    } else {
      fa *= 0.5;
    }
    b = c;
    fb = fc;
  }
  for (int it = 0; it < 2; ++it) {
    const Vec3 p = o + b * d;
    double gx = 0.0, gy = 0.0;
    const double f = p.z() - height(p.x(), p.y(), &gx, &gy);
    const double df = d.z() - gx * d.x() - gy * d.y();
    if (std::abs(df) > 1e-6) b -= std::clamp(f / df, -0.5, 0.5);
  }
  return std::clamp(b, lo_r, hi_r);
}

Vec3 HeightField::normal(double x, double y) const {
  double gx = 0.0, gy = 0.0;
  height(x, y, &gx, &gy);
  return Vec3(-gx, -gy, 1.0).normalized();
}

}  // namespace legofn::sim
