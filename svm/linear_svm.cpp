// Linear soft-margin SVM: minimise 0.5 w'w + C sum_i max(0, 1 - y_i (w'x_i + b)) exactly.
//
// Method. The points are centred and scaled to unit RMS, an exact change of variables
// (x = mu + s u, v = s w, C' = C s^2; the bias absorbs the centre), then, from w = 0, b = 0:
//  1. gradient descent of the conjugate-gradient kind (Polak-Ribiere+, preconditioned, with
//     exact line searches) on the hinge smoothed over a band of width mu, mu = 1, 0.1, 0.01,
//     ... each stage warm-started from the last (smoothed_cg.cpp);
//  2. after every stage an exact polish (kkt_polish.cpp): the partition of the points into
//     inside / on / outside the margin is read off the iterate and the KKT system of the
//     unsmoothed problem is solved on it; the candidate is kept only if it is better.
// Why it converges. The smoothed objective is convex, C^1 and piecewise quadratic; CG with
// exact line searches decreases it monotonically, and once the zones stop changing it is a
// single quadratic in d + 1 variables that d + 1 conjugate steps minimise. As mu -> 0 the
// smoothed minimiser's partition becomes the exact optimum's, on which the polish is exact.
// A fixed-step (accelerated) gradient would need ~sqrt(C s^2 N / mu) steps, hopeless at large
// scales; CG with exact line searches is indifferent to that conditioning.
// Certificate. Every stage offers a dual point alpha in [0, C'] with y'alpha = 0 (the smoothed
// multipliers and the polish's, the heavier class scaled down); the run stops once
// (P - D) / max(P, 1e-12) <= tolerance, with P the objective at the returned (w, b) and both
// measured on the rescaled problem (the ratio is scale-free: P' = s^2 P, D' = s^2 D).
#include "svm/linear_svm.hpp"

#include <algorithm>
#include <cmath>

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

}  // namespace

SvmResult train_linear_svm(const Eigen::Ref<const Eigen::MatrixXd>& X,
                           const Eigen::Ref<const Eigen::VectorXd>& y, const SvmOptions& options) {
  const int N = static_cast<int>(y.size()), d = static_cast<int>(X.cols());
  const double C = options.C;
  SvmResult result;
  result.w = Eigen::VectorXd::Zero(d);
  if (X.rows() != N || !X.allFinite() || !y.allFinite() || !(C > 0.0) || !std::isfinite(C)) {
    result.objective = std::isfinite(C) ? C * N : 0.0;  // the start w = 0, b = 0, unsolved
    result.mean_hinge = 1.0;
    result.duality_gap = 1.0;
    return result;
  }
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
  pb.positives = positives;
  pb.Z.resize(N, d + 1);
  for (int i = 0, pos = 0, neg = positives; i < N; ++i) {
    const int row = sign[i] > 0.0 ? pos++ : neg++;
    pb.Z.row(row).head(d) = sign[i] * (X.row(i) - centre) / s;
    pb.Z(row, d) = sign[i];
  }
  const detail::ScaledSolution sol =
      detail::solve_scaled(pb, options.tolerance, options.max_iterations);

  // Back to the caller's units. Where C s^2 is large the true objective is far below
  // C * N * eps, so margins that round to just under 1 would dominate it: inflate (w, b)
  // by a few ulps if that lowers the objective as evaluated in floating point.
  const Eigen::VectorXd w = sol.theta.head(d) / s;
  const double b = sol.theta[d] - centre.dot(w);
  Evaluation best = evaluate(X, sign, w, b, C);
  double best_factor = 1.0;
  for (double inflate = 4.0 * 0x1p-52; inflate < 1e-10; inflate *= 4.0) {
    const Evaluation e = evaluate(X, sign, (1.0 + inflate) * w, (1.0 + inflate) * b, C);
    if (e.objective < best.objective) best = e, best_factor = 1.0 + inflate;
  }
  result.w = best_factor * w;
  result.b = best_factor * b;
  const double primal = best.objective * s * s;
  result.duality_gap = std::max(0.0, (primal - sol.dual) / std::max(primal, 1e-12));
  result.iterations = sol.iterations;
  result.converged = std::isfinite(result.duality_gap) && result.duality_gap <= options.tolerance;
  return fill(result, best, N);
}

}  // namespace wam::svm
