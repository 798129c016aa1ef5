#pragma once
// Sines for the floor relief, which would take ~10^6 of them a sweep: std::sin costs ~25 ns
// each. Both kernels are branch-free, so that Eigen evaluates them on SIMD packets of
// arguments: fastSin stays within 2 ulp of std::sin (2.3e-16 in absolute terms), roughSin
// within kRoughSinError at half the cost, enough to tell most floor samples apart.

#include <Eigen/Core>

namespace legofn::sim::detail {

/// Largest |x| that the kernels reduce exactly enough: n pi with n below 2^20 (pi's two
/// leading parts have 33 significant bits, so n times them is exact). Beyond, use std::sin.
constexpr double kFastSinMaxArg = 1.0e6;
/// Bound on |roughSin(x) - sin(x)| for |x| < kFastSinMaxArg: the Taylor series' remainder
/// (pi/2)^9 / 9! = 1.6e-4, plus the one-part reduction's error (below 1e-10).
constexpr double kRoughSinError = 2e-4;

constexpr double kInvPi = 0x1.45f306dc9c883p-2;
constexpr double kRound = 0x1.8p52;  // adding and removing it rounds to the nearest integer

/// sin(n pi + r) = (-1)^n sin r; n - 2 round(n / 2 - 1/4) is n mod 2 without ties.
template <typename T>
EIGEN_ALWAYS_INLINE T signOfHalfTurns(const T& n, const T& sin_r) {
  const T odd = n - 2.0 * ((n * 0.5 - 0.25 + kRound) - kRound);
  return sin_r * (1.0 - 2.0 * odd);
}

/// T is double or an Eigen array of doubles.
template <typename T>
EIGEN_ALWAYS_INLINE T fastSin(const T& x) {
  // Cody-Waite reduction x = n pi + r, |r| <= pi / 2, with pi split into three parts.
  constexpr double kPiA = 0x1.921fb544p+1;
  constexpr double kPiB = 0x1.0b4611a6p-33;
  constexpr double kPiC = 0x1.3198a2e037073p-68;
  const T n = (x * kInvPi + kRound) - kRound;
  const T r = ((x - n * kPiA) - n * kPiB) - n * kPiC;
  const T r2 = r * r;
  // Taylor series to r^21: the truncation error is below 1.3e-18 for |r| <= pi / 2.
  const T p =
      r +
      r * r2 *
          (-1.0 / 6 +
           r2 * (1.0 / 120 +
                 r2 * (-1.0 / 5040 +
                       r2 * (1.0 / 362880 +
                             r2 * (-1.0 / 39916800 +
                                   r2 * (1.0 / 6227020800 +
                                         r2 * (-1.0 / 1307674368000 +
                                               r2 * (1.0 / 355687428096000 +
                                                     r2 * (-1.0 / 121645100408832000.0 +
                                                           r2 * (1.0 /
                                                                 51090942171709440000.0))))))))));
  return signOfHalfTurns(n, p);
}

/// sin(x) within kRoughSinError.
template <typename T>
EIGEN_ALWAYS_INLINE T roughSin(const T& x) {
  constexpr double kPi = 0x1.921fb54442d18p+1;
  const T n = (x * kInvPi + kRound) - kRound;
  const T r = x - n * kPi;
  const T r2 = r * r;
  return signOfHalfTurns(n, T(r + r * r2 * (-1.0 / 6 + r2 * (1.0 / 120 + r2 * (-1.0 / 5040)))));
}

}  // namespace legofn::sim::detail
