#pragma once
// Branch-free sine and cosine of an angle given in turns (phi = 2pi t), for the warps' inner
// loops. Reduction is exact in turns: n = round(4t), f = 4t - n in [-1/2, 1/2] (no rounding), so
// r = f pi/2 lies in [-pi/4, pi/4] and the quadrant n mod 4 swaps and negates. On that interval
// the Taylor series to r^15 (sine) and r^16 (cosine) truncate below 5e-17, so the result is
// within a few ulp of the correctly rounded value for every t (tested in fast_trig_test.cpp).
#include <bit>
#include <cstdint>

namespace ls {

struct SinCos {
  double sin = 0.0;
  double cos = 1.0;
};

/// sin and cos of 2pi t, for finite t with |t| < 2^50.
inline SinCos sinCosTurns(double t) {
  constexpr double kQuarterTurn = 1.57079632679489661923;  // pi / 2
  // Quadrant: n = round(4t) (add-and-subtract 1.5 * 2^52 rounds to nearest even)
  constexpr double kRound = 6755399441055744.0;
  const double x = 4.0 * t;
  const double nd = (x + kRound) - kRound;
  const double r = (x - nd) * kQuarterTurn;
  const double z = r * r;
  // sin r = r - r^3/3! + ... - r^15/15!; cos r = 1 - r^2/2! + ... + r^16/16!
  const double ps =
      -1.0 / 6.0 +
      z * (1.0 / 120.0 +
           z * (-1.0 / 5040.0 +
                z * (1.0 / 362880.0 +
                     z * (-1.0 / 39916800.0 +
                          z * (1.0 / 6227020800.0 + z * (-1.0 / 1307674368000.0))))));
  const double pc =
      1.0 / 24.0 +
      z * (-1.0 / 720.0 +
           z * (1.0 / 40320.0 +
                z * (-1.0 / 3628800.0 +
                     z * (1.0 / 479001600.0 +
                          z * (-1.0 / 87178291200.0 + z * (1.0 / 20922789888000.0))))));
  const double s = r + r * z * ps;
  const double c = 1.0 - 0.5 * z + z * z * pc;
  // Quadrant n mod 4: (cos, sin) of r + n pi/2 is (c, s), (-s, c), (-c, -s), (s, -c)
  const auto n = static_cast<std::uint64_t>(static_cast<std::int64_t>(nd));
  const std::uint64_t swap = 0 - (n & 1u);  // all ones on odd quadrants
  const std::uint64_t si = std::bit_cast<std::uint64_t>(s);
  const std::uint64_t ci = std::bit_cast<std::uint64_t>(c);
  std::uint64_t outS = (si & ~swap) | (ci & swap);
  std::uint64_t outC = (ci & ~swap) | (si & swap);
  outS ^= ((n >> 1) & 1u) << 63;        // sin negates in quadrants 2, 3
  outC ^= (((n + 1) >> 1) & 1u) << 63;  // cos negates in quadrants 1, 2
  return {std::bit_cast<double>(outS), std::bit_cast<double>(outC)};
}

/// sin and cos of a + d from sin a, cos a and a small d (|d| <= 0.05): the series of sin d to
/// d^7 and cos d to d^8 truncate below 1e-19 there, then the angle-addition formulas.
inline SinCos rotateSmall(const SinCos& a, double d) {
  const double z = d * d;
  const double sd = d + d * z * (-1.0 / 6.0 + z * (1.0 / 120.0 + z * (-1.0 / 5040.0)));
  const double cd = 1.0 - 0.5 * z + z * z * (1.0 / 24.0 + z * (-1.0 / 720.0 + z * (1.0 / 40320.0)));
  return {a.sin * cd + a.cos * sd, a.cos * cd - a.sin * sd};
}

}  // namespace ls
