#pragma once
// Internal to svm/: the exact line search of the CG descent on F_mu (smoothed_cg.hpp), shared by
// the general path (smoothed_cg.cpp) and the fixed-size fast path (small_solver.cpp), which differ
// only in how they pass over the points.
#include <cmath>
#include <limits>

namespace wam::svm::detail {

// The root t > 0 of phi'(t), phi(t) = F_mu(theta + t p), given derivative(t, slope), which returns
// phi'(t) (continuous, piecewise linear, nondecreasing) and sets slope to its derivative on the
// piece containing t. Newton (exact within one linear piece) while it stays inside the bracket
// and halves it, else the Illinois variant of regula falsi. 0 where p is not a descent direction.
template <class Derivative>
double exact_line_search(Derivative&& derivative) {
  double slope = 0.0;
  const double d0 = derivative(0.0, slope);
  if (!(d0 < 0.0)) return 0.0;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double lo = 0.0, dlo = d0, hi = kInf, dhi = 0.0, width = kInf;
  int side = 0;  // the end that moved last: -1 lo, +1 hi
  bool newton_ok = true;
  double t = slope > 0.0 ? -d0 / slope : 1.0;
  for (int k = 0; k < 100; ++k) {
    const double dt = derivative(t, slope);
    if (std::abs(dt) <= 1e-13 * std::abs(d0)) return t;
    if (dt < 0.0) {
      lo = t, dlo = dt;
      if (side < 0) dhi *= 0.5;
      side = -1;
    } else {
      hi = t, dhi = dt;
      if (side > 0) dlo *= 0.5;
      side = 1;
    }
    const double newton = slope > 0.0 ? t - dt / slope : kInf;
    if (hi == kInf) {  // not bracketed yet
      t = newton > lo && newton < kInf ? newton : 4.0 * lo;
      continue;
    }
    if (hi - lo <= 1e-15 * hi) break;
    newton_ok = newton_ok && hi - lo <= 0.5 * width;
    width = hi - lo;
    if (newton_ok && newton > lo && newton < hi) {
      t = newton;
    } else {
      t = lo - dlo * (hi - lo) / (dhi - dlo);
      if (!(t > lo && t < hi)) t = 0.5 * (lo + hi);
      newton_ok = true;
    }
  }
  return lo > 0.0 ? lo : (hi < kInf ? hi : 0.0);
}

}  // namespace wam::svm::detail
