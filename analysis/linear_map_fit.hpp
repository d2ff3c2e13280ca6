#pragma once
// The least-squares linear map between two sets of paired samples (README.md, "dynamics"): rows
// x_i of X (n x k_in) and y_i of Y (n x k_out), A minimising sum_i |y_i - A x_i|^2 + lambda |A|_F^2
// with lambda = ridge tr(X'X) / k_in (ridge relative to the mean eigenvalue of X'X: scale-free),
// solved as one least-squares problem [X; sqrt(lambda) I] A' = [Y; 0] by column-pivoting
// Householder QR (never the normal equations), with its fit quality.
#include <Eigen/Dense>
#include <cstdint>

namespace wam::analysis {

struct LinearMapFit {
  Eigen::MatrixXd A;          // k_out x k_in: y ~ A x
  std::int64_t samples = 0;   // n
  Eigen::Index rank = 0;      // numerical rank of X (QR's default threshold), at most k_in
  // Centred: 1 - SS_res / sum_i |y_i - mean y|^2 (the map has no intercept: a map that gets only
  // the mean right scores 0 or less, not close to 1).
  double r2 = 0.0;
  // Leave-one-out (predicted) R^2: the same with each residual e_i / (1 - h_ii), h the hat matrix
  // of the (ridge) fit: what the map predicts for a sample it was not fitted on. -inf when some
  // sample alone determines a direction (h_ii = 1).
  double r2_loo = 0.0;
  double residual = 0.0;      // |Y - X A'|_F / |Y|_F
  // ridge = 0 and rank < k_in (so also n < k_in): the map is not determined by the samples.
  bool underdetermined = false;
};

// The largest ridge (relative to the mean eigenvalue of X'X) fit_linear_map takes: above it the
// map is shrunk to nothing but rounding (|A| ~ 1 / ridge), and near double's range lambda itself
// overflows (ridge 1e308: lambda = inf, A NaN).
inline constexpr double kMaxRidge = 1e12;

// Throws std::invalid_argument when X and Y differ in rows, have none, or ridge is not in [0, kMaxRidge].
LinearMapFit fit_linear_map(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, double ridge = 0.0);

}  // namespace wam::analysis
