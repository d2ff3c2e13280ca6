#pragma once
// Internal to svm/: the SVM after centring and rescaling the points (see linear_svm.cpp),
//   minimise  P(theta) = 0.5 |v|^2 + c * sum_i max(0, 1 - z_i' theta),   theta = (v, bias),
// with rows z_i = y_i (u_i, 1) of Z (so the last column of Z holds the labels). Its dual is
//   maximise  D(alpha) = sum alpha - 0.5 |Zv' alpha|^2,   0 <= alpha <= c,   y' alpha = 0,
// Zv being Z without its last column; P(theta) >= D(alpha) for every feasible pair.
#include <Eigen/Dense>

#include <vector>

namespace wam::svm::detail {

struct ScaledProblem {
  Eigen::MatrixXd Z;  // N x n, n = d + 1; the positive points come first
  int positives = 0;
  double c = 0.0;
  int N() const { return static_cast<int>(Z.rows()); }
  int n() const { return static_cast<int>(Z.cols()); }
};

// Where a point sits relative to the margin: alpha = 0, 0 <= alpha <= c, alpha = c.
enum Zone : signed char { kOutside = 0, kOnMargin = 1, kInside = 2 };

// P(theta), given the margins m = Z theta.
double primal_objective(const ScaledProblem& pb, const Eigen::VectorXd& theta,
                        const Eigen::VectorXd& margins);

// Makes alpha (already in [0, c]) satisfy y' alpha = 0 by scaling down the heavier class,
// which keeps it in the box, and returns D(alpha).
double project_and_dual(const ScaledProblem& pb, Eigen::VectorXd& alpha);

// Exact minimiser of the piecewise-quadratic primal restricted to a partition of the points
// (zone per point): Z_M theta = 1 on the margin set M, stationarity with alpha = c on the
// inside set. Minimum-norm corrections from theta where the partition leaves freedom.
// Writes the candidate theta and its multipliers alpha (clipped to [0, c]); returns false
// when the linear algebra breaks down (non-finite).
bool polish_on_partition(const ScaledProblem& pb, const Eigen::VectorXd& theta,
                         const Eigen::VectorXd& margins, const std::vector<signed char>& zone,
                         Eigen::VectorXd& theta_out, Eigen::VectorXd& alpha_out);

struct ScaledSolution {
  Eigen::VectorXd theta;
  Eigen::VectorXd alpha;  // the dual certificate: feasible, D(alpha) = dual
  double primal = 0.0;
  double dual = 0.0;
  int iterations = 0;
};

// From theta = 0: CG descent on the smoothed hinge with continuation, polishing and a duality-gap
// certificate (solve_scaled.cpp). Stops once (primal - dual) / max(primal, 1e-12) <= tolerance.
// With allow_fast (the default) problems with n <= 4 and c <= 1e3 first try solve_small.
ScaledSolution solve_scaled(const ScaledProblem& pb, double tolerance, int max_iterations,
                            bool allow_fast = true);

// The fast path of solve_scaled for n <= 4 (small_solver.cpp): the same method in fixed-size
// algebra without allocations per iteration. Writes its best primal and dual points to
// out (a valid, possibly loose, certificate) and returns whether their gap is within tolerance;
// false, with out untouched, for n > 4.
bool solve_small(const ScaledProblem& pb, double tolerance, int max_iterations,
                 ScaledSolution& out);

}  // namespace wam::svm::detail
