#include "analysis/linear_map_fit.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace wam::analysis {

LinearMapFit fit_linear_map(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, double ridge) {
  if (X.rows() != Y.rows() || X.rows() < 1 || X.cols() < 1 || Y.cols() < 1)
    throw std::invalid_argument("fit_linear_map: X and Y need the same number (> 0) of rows");
  if (!(ridge >= 0 && ridge <= kMaxRidge)) throw std::invalid_argument("fit_linear_map: ridge must be a number in [0, 1e12]");
  const Eigen::Index n = X.rows(), k = X.cols();
  const double lambda = ridge * X.squaredNorm() / static_cast<double>(k);
  const Eigen::Index extra = lambda > 0 ? k : 0;
  Eigen::MatrixXd lhs = Eigen::MatrixXd::Zero(n + extra, k), rhs = Eigen::MatrixXd::Zero(n + extra, Y.cols());
  lhs.topRows(n) = X;
  rhs.topRows(n) = Y;
  if (extra > 0) lhs.bottomRows(k) = std::sqrt(lambda) * Eigen::MatrixXd::Identity(k, k);
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(lhs);

  LinearMapFit fit;
  fit.samples = n;
  fit.rank = Eigen::ColPivHouseholderQR<Eigen::MatrixXd>(X).rank();
  fit.underdetermined = lambda == 0 && fit.rank < k;
  fit.A = qr.solve(rhs).transpose();
  const Eigen::MatrixXd residuals = Y - X * fit.A.transpose();
  const double ss_res = residuals.squaredNorm();
  const double ss_tot = (Y.rowwise() - Y.colwise().mean()).squaredNorm();
  const double y_norm = Y.norm();
  fit.residual = y_norm > 0 ? std::sqrt(ss_res) / y_norm : 0.0;
  fit.r2 = ss_tot > 0 ? 1.0 - ss_res / ss_tot : (ss_res == 0 ? 1.0 : -std::numeric_limits<double>::infinity());

  // The hat matrix of the augmented problem is Q1 Q1' (Q1: the first n rows of the thin Q over
  // the rank columns), so h_ii = |row i of Q1|^2.
  const Eigen::Index rank = qr.rank();
  const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(n + extra, rank);
  double press = 0.0;
  bool alone = false;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double leverage = Q.row(i).squaredNorm();
    if (1.0 - leverage <= 1e-10) {
      alone = true;
      break;
    }
    press += residuals.row(i).squaredNorm() / ((1.0 - leverage) * (1.0 - leverage));
  }
  fit.r2_loo = alone || !(ss_tot > 0) ? -std::numeric_limits<double>::infinity() : 1.0 - press / ss_tot;
  return fit;
}

}  // namespace wam::analysis
