#pragma once
// Linear soft-margin SVM trained by a gradient-descent-family method:
//   minimise 0.5 w'w + C * sum_i max(0, 1 - y_i (w'x_i + b))   from w = 0, b = 0.
// Pure numerics on Eigen types; no file or CLI knowledge.
#include <Eigen/Dense>

namespace wam::svm {

// The largest C the CLI accepts: where the solver is exact on points of unit RMS (the metric's
// default scaling). On data/example.h5 every row is certified (relative duality gap <= 1e-7) up
// to C = 1e20; from about 1e22 the certificate fails on many rows (what that costs in time:
// docs/method.md). Above the bound (or where C s^2 is large for points of RMS s) the result is
// still finite, and converged only with a finite certificate.
inline constexpr double kMaxExactC = 1e15;

struct SvmOptions {
  double C = 10.0;
  // Converged when the relative duality gap (primal - dual) / max(primal, 1e-12) is below this.
  double tolerance = 1e-7;
  int max_iterations = 200000;
};

struct SvmResult {
  Eigen::VectorXd w;        // d
  double b = 0.0;
  double objective = 0.0;   // 0.5 w'w + C sum hinge
  double mean_hinge = 0.0;  // (1/N) sum max(0, 1 - y (w'x + b))
  double accuracy = 0.0;    // fraction with y (w'x + b) > 0
  double duality_gap = 0.0; // relative gap at the returned point (certificate of optimality)
  int iterations = 0;
  bool converged = false;
};

// X: N x d points (rows), y: N labels in {+1, -1}. Both classes may be empty or degenerate;
// the result is always finite.
SvmResult train_linear_svm(const Eigen::Ref<const Eigen::MatrixXd>& X,
                           const Eigen::Ref<const Eigen::VectorXd>& y,
                           const SvmOptions& options = {});

}  // namespace wam::svm
