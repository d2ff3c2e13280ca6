// Linear soft-margin SVM: minimise 0.5 w'w + C sum_i max(0, 1 - y_i (w'x_i + b)) exactly.
//
// Method. The points are centred and scaled to unit RMS, an exact change of variables
// (x = centre + s u, v = s w, c = C s^2; the bias absorbs the centre). Then, from w = 0, b = 0:
//  1. gradient descent of the conjugate-gradient kind (Polak-Ribiere+, preconditioned, exact
//     line searches) on the hinge smoothed over a band of width mu below the margin, for
//     mu = 0.03, 0.003, ..., each stage warm-started from the last (smoothed_cg.cpp);
//  2. after every stage an exact polish (kkt_polish.cpp): the partition of the points into
//     inside / on / outside the margin is read off the smoothed iterate and the KKT system of
//     the unsmoothed problem is solved on it; the candidate is kept only if it is better;
//  3. only where c > 1e3 (points far from unit scale): the same along c = 1e3, 1e5, ..., C s^2,
//     each level warm-started from the last (solve_scaled.cpp).
// Why it converges. The smoothed objective is convex, C^1 and piecewise quadratic; CG with
// exact line searches decreases it monotonically, and once the zones stop changing it is one
// quadratic in d + 1 variables, which d + 1 conjugate steps minimise. As mu -> 0 the smoothed
// minimiser's partition becomes the exact optimum's, on which the polish is exact. (A
// fixed-step, even accelerated, gradient method needs ~sqrt(c N / mu) steps per digit: hopeless
// at large scales; CG with exact line searches does not care about that conditioning.)
// Certificate. Each stage yields dual points alpha in [0, c] with y'alpha = 0 (the smoothed
// multipliers and the polish's, the heavier class scaled down); the run stops once the
// relative gap (P - D) / max(P, 1e-12) <= tolerance. P and D are those of the rescaled
// problem, P' = s^2 P, so the ratio is that of the caller's problem and scale-free; P is
// re-evaluated at the returned (w, b).
#include "wamsep/linear_svm.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "svm/scaled_problem.hpp"

namespace wam::svm {
namespace {

struct Evaluation {
  double objective = 0.0, hinge = 0.0, accuracy = 0.0;
};

Evaluation evaluate(const Eigen::Ref<const Eigen::MatrixXd>& X, const Eigen::VectorXd& sign,
                    const Eigen::VectorXd& w, double b, double C) {
  const Eigen::ArrayXd margins = sign.array() * ((X * w).array() + b);
  Evaluation e;
  e.hinge = (1.0 - margins).max(0.0).sum();
  e.objective = 0.5 * w.squaredNorm() + C * e.hinge;
  e.accuracy = (margins > 0.0).count();
  return e;
}

SvmResult fill(SvmResult r, const Evaluation& e, int N) {
  r.objective = e.objective;
  r.mean_hinge = N > 0 ? e.hinge / N : 0.0;
  r.accuracy = N > 0 ? e.accuracy / N : 0.0;
  return r;
}

// The start w = 0, b = 0, reported as not converged: P = C N, D = 0 at alpha = 0, gap 1.
SvmResult unsolved(int N, int d, double C) {
  SvmResult r;
  r.w = Eigen::VectorXd::Zero(d);
  r.objective = std::isfinite(C) ? std::min(C * N, std::numeric_limits<double>::max()) : 0.0;
  r.mean_hinge = 1.0;
  r.duality_gap = 1.0;
  return r;
}

}  // namespace

SvmResult train_linear_svm(const Eigen::Ref<const Eigen::MatrixXd>& X,
                           const Eigen::Ref<const Eigen::VectorXd>& y, const SvmOptions& options) {
  const int N = static_cast<int>(y.size()), d = static_cast<int>(X.cols());
  const double C = options.C;
  if (X.rows() != N || !X.allFinite() || !y.allFinite() || !(C > 0.0) || !std::isfinite(C)) {
    return unsolved(N, d, C);
  }
  SvmResult result;
  result.w = Eigen::VectorXd::Zero(d);
  result.converged = true;
  if (N == 0) return result;
  const Eigen::VectorXd sign = (y.array() > 0.0).select(Eigen::VectorXd::Ones(N), -1.0);
  const int positives = static_cast<int>((sign.array() > 0.0).count());
  if (positives == 0 || positives == N) {  // one class: w = 0, b = +-1 has zero loss
    result.b = positives > 0 ? 1.0 : -1.0;
    return fill(result, evaluate(X, sign, result.w, result.b, C), N);
  }

  const Eigen::RowVectorXd centre = X.colwise().mean();
  double s = std::sqrt((X.rowwise() - centre).squaredNorm() / N);
  if (!(s > 0.0) || !std::isfinite(s)) s = 1.0;  // all points identical
  detail::ScaledProblem pb;
  pb.c = C * s * s;
  if (!(pb.c > 0.0) || !std::isfinite(pb.c)) return unsolved(N, d, C);  // beyond double range
  pb.positives = positives;
  pb.Z.resize(N, d + 1);
  for (int i = 0, pos = 0, neg = positives; i < N; ++i) {
    const int row = sign[i] > 0.0 ? pos++ : neg++;
    pb.Z.row(row).head(d) = sign[i] * (X.row(i) - centre) / s;
    pb.Z(row, d) = sign[i];
  }
  const detail::ScaledSolution sol =
      detail::solve_scaled(pb, options.tolerance, options.max_iterations);

  // Back to the caller's units. Where C s^2 is large the optimum is far below C N eps, and
  // margins that round to just under 1 would dominate the objective as evaluated: then
  // inflate (w, b) by a few ulps if that lowers it.
  Eigen::VectorXd w = sol.theta.head(d) / s;
  double b = sol.theta[d] - centre.dot(w);
  Evaluation best = evaluate(X, sign, w, b, C);
  if (best.objective * s * s - sol.primal > 0.01 * options.tolerance * sol.primal) {
    double factor = 1.0;
    for (double inflate = 0x1p-50; inflate < 1e-10; inflate *= 4.0) {
      const Evaluation e = evaluate(X, sign, (1.0 + inflate) * w, (1.0 + inflate) * b, C);
      if (e.objective < best.objective) best = e, factor = 1.0 + inflate;
    }
    w *= factor;
    b *= factor;
  }
  if (!w.allFinite() || !std::isfinite(b) || !std::isfinite(best.objective)) {
    return unsolved(N, d, C);
  }
  result.w = w;
  result.b = b;
  const double primal = best.objective * s * s;
  const double gap = (primal - sol.dual) / std::max(primal, 1e-12);
  if (!std::isfinite(gap)) return unsolved(N, d, C);  // P or D beyond double range: no certificate
  result.duality_gap = std::max(0.0, gap);
  result.iterations = sol.iterations;
  result.converged = result.duality_gap <= options.tolerance;
  return fill(result, best, N);
}

}  // namespace wam::svm
