// The solver of the rescaled problem (scaled_problem.hpp): continuation in the smoothing
// width mu of the CG descent (smoothed_cg.hpp), a KKT polish after every stage, and, for
// large c, continuation in c. Keeps the best primal point and the best dual certificate.
#include <algorithm>
#include <cmath>
#include <limits>

#include "svm/scaled_problem.hpp"
#include "svm/smoothed_cg.hpp"

namespace wam::svm::detail {
namespace {

// Up to this c the smoothed problem is conditioned well enough to be solved directly.
constexpr double kDirectC = 1e3;
// The smoothing widths: mu = kFirstMu, kFirstMu / 10, ... down to kLastMu.
constexpr double kFirstMu = 0.03, kLastMu = 1e-15;

struct Best {
  Eigen::VectorXd theta, alpha;
  double primal = std::numeric_limits<double>::infinity();
  double dual = -std::numeric_limits<double>::infinity();
  double gap() const {
    return std::isfinite(primal) ? (primal - dual) / std::max(primal, 1e-12) : std::numeric_limits<double>::infinity();
  }
  // Only finite values: an overflowed dual (+inf) would certify anything.
  void offer_primal(const Eigen::VectorXd& t, double p) {
    if (std::isfinite(p) && p < primal) theta = t, primal = p;
  }
  void offer_dual(const Eigen::VectorXd& a, double dv) {
    if (std::isfinite(dv) && dv > dual) alpha = a, dual = dv;
  }
};

// Where c is large the optimum is far below c * N * eps, so margins that round to just
// under 1 would dominate P: scale theta up by a few ulps when that lowers it.
double inflate_margins(const ScaledProblem& pb, Eigen::VectorXd& theta, Eigen::VectorXd& m) {
  const int d = pb.n() - 1;
  double best = primal_objective(pb, theta, m), best_factor = 1.0;
  for (double inflate = 0x1p-50; inflate < 1e-10; inflate *= 4.0) {
    const double hinge = (1.0 - (1.0 + inflate) * m.array()).max(0.0).sum();
    const double p =
        0.5 * (1.0 + inflate) * (1.0 + inflate) * theta.head(d).squaredNorm() + pb.c * hinge;
    if (p < best) best = p, best_factor = 1.0 + inflate;
  }
  theta *= best_factor;
  m *= best_factor;
  return best;
}

// Polishes on the partition `zones` (if given) and, for large c, where the margins of points
// on the margin are 1 only to rounding, on bands of margins around 1. Offers the candidates
// to best; moves theta to a candidate that beats p_theta. Skips a partition equal to `last`.
void polish(const ScaledProblem& pb, const Eigen::VectorXd& theta_in, const Eigen::VectorXd& m,
            const std::vector<signed char>* zones, double tolerance, Best& best,
            Eigen::VectorXd& theta, double p_theta, std::vector<signed char>& last) {
  const int N = pb.N();
  std::vector<signed char> zone(N);
  Eigen::VectorXd polished, alpha, margins;
  for (double band : {0.0, 1e-9, 1e-6}) {
    if (band == 0.0 ? zones == nullptr : pb.c <= kDirectC) continue;
    for (int i = 0; i < N; ++i) {
      const Zone by_band = m[i] < 1.0 - band ? kInside : m[i] > 1.0 + band ? kOutside : kOnMargin;
      zone[i] = band == 0.0 ? (*zones)[i] : static_cast<signed char>(by_band);
    }
    if (zone == last) continue;
    last = zone;
    if (!polish_on_partition(pb, theta_in, m, zone, polished, alpha)) continue;
    margins.noalias() = pb.Z * polished;
    const double p = inflate_margins(pb, polished, margins);
    best.offer_primal(polished, p);
    best.offer_dual(alpha, project_and_dual(pb, alpha));
    if (p < p_theta) theta = polished, p_theta = p;
    if (best.gap() <= tolerance) return;
  }
}

// Continuation in mu at the c of pb, from theta (left at the warm start reached).
int solve_level(const ScaledProblem& pb, double tolerance, int max_iterations, Best& best,
                Eigen::VectorXd& theta) {
  SmoothedCg cg(pb);
  std::vector<signed char> last;
  int iterations = 0;
  for (double mu = kFirstMu;
       mu >= kLastMu && best.gap() > tolerance && iterations < max_iterations; mu *= 0.1) {
    cg.start_stage(theta, mu);
    // F_mu - min F_mu <= c mu / 200 puts the margins of the points on the band within about
    // mu / 10 of the smoothed optimum's, enough to read its partition off them.
    const double target = std::max(0.005 * pb.c * mu, 0.1 * tolerance * cg.primal());
    iterations += cg.run_stage(std::min(50 * pb.n(), max_iterations - iterations), target);
    theta = cg.theta();
    best.offer_primal(theta, cg.primal());
    best.offer_dual(cg.alpha(), cg.dual());
    polish(pb, cg.theta(), cg.margins(), &cg.zones(), tolerance, best, theta, cg.primal(), last);
  }
  return iterations;
}

// Starts best at theta (w = 0, b = 0 at first: P = c N) and a known dual point.
void restart(const ScaledProblem& pb, const Eigen::VectorXd& theta, Eigen::VectorXd alpha,
             Best& best) {
  best = Best{};
  best.theta = theta;  // kept even if P(theta) overflows: the next level starts from it
  const Eigen::VectorXd margins = pb.Z * theta;
  best.offer_primal(theta, primal_objective(pb, theta, margins));
  best.offer_dual(alpha, project_and_dual(pb, alpha));
  if (!std::isfinite(best.dual)) best.alpha = Eigen::VectorXd::Zero(pb.N()), best.dual = 0.0;  // D(0) = 0
}

}  // namespace

ScaledSolution solve_scaled(const ScaledProblem& pb, double tolerance, int max_iterations,
                            bool allow_fast) {
  int fast_iterations = 0;
  if (allow_fast && pb.c <= kDirectC && pb.n() <= 4) {
    ScaledSolution fast;
    if (solve_small(pb, tolerance, max_iterations, fast)) return fast;
    fast_iterations = fast.iterations;  // not certified: the general path, from the start
  }
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(pb.n());
  Best best;
  restart(pb, theta, Eigen::VectorXd::Zero(pb.N()), best);
  int iterations = 0;
  if (pb.c <= kDirectC) {
    iterations = solve_level(pb, tolerance, max_iterations, best, theta);
    return {best.theta, best.alpha, best.primal, best.dual, fast_iterations + iterations};
  }
  // Large c (points far from unit RMS: c = C s^2) turns the smoothed problem into a stiff
  // penalty problem. Follow the regularisation path instead: c = 1e3, 1e5, ... up to c,
  // each level warm-started from the last and first tried by a polish on its partition.
  ScaledProblem level = pb;
  for (double c = kDirectC;; c = std::min(pb.c, 100.0 * c)) {
    level.c = c;
    if (c > kDirectC) {
      theta = best.theta;
      restart(level, theta, best.alpha, best);  // the old dual point stays feasible
      const Eigen::VectorXd margins = level.Z * theta;
      std::vector<signed char> last;
      polish(level, theta, margins, nullptr, tolerance, best, theta, best.primal, last);
    } else {
      restart(level, theta, Eigen::VectorXd::Zero(pb.N()), best);
    }
    if (best.gap() > tolerance) {
      iterations += solve_level(level, tolerance, max_iterations - iterations, best, theta);
    }
    if (c >= pb.c) break;
  }
  return {best.theta, best.alpha, best.primal, best.dual, iterations};
}

}  // namespace wam::svm::detail
