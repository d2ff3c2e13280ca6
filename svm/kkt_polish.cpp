// Objective, dual certificate and the exact KKT polish of the rescaled SVM (scaled_problem.hpp).
#include "svm/scaled_problem.hpp"

#include <algorithm>
#include <cmath>

namespace wam::svm::detail {

double primal_objective(const ScaledProblem& pb, const Eigen::VectorXd& theta,
                        const Eigen::VectorXd& margins) {
  const int d = pb.n() - 1;
  const double hinge = (1.0 - margins.array()).max(0.0).sum();
  return 0.5 * theta.head(d).squaredNorm() + pb.c * hinge;
}

double project_and_dual(const ScaledProblem& pb, Eigen::VectorXd& alpha) {
  const auto y = pb.Z.col(pb.n() - 1).array();
  const double pos = (y > 0).select(alpha.array(), 0.0).sum();
  const double neg = alpha.sum() - pos;
  if (pos > neg) {
    alpha = (y > 0).select(alpha.array() * (neg / pos), alpha.array()).matrix();
  } else if (neg > pos) {
    alpha = (y < 0).select(alpha.array() * (pos / neg), alpha.array()).matrix();
  }
  const int d = pb.n() - 1;
  const Eigen::VectorXd v = pb.Z.leftCols(d).transpose() * alpha;
  return alpha.sum() - 0.5 * v.squaredNorm();
}

bool polish_on_partition(const ScaledProblem& pb, const Eigen::VectorXd& theta,
                         const Eigen::VectorXd& margins, const std::vector<signed char>& zone,
                         Eigen::VectorXd& theta_out, Eigen::VectorXd& alpha_out) {
  const int N = pb.N(), n = pb.n(), d = n - 1;
  const double c = pb.c;
  // g_inside = sum over the inside set of z_i; G, q: normal equations of Z_M delta = 1 - Z_M theta.
  Eigen::VectorXd g_inside = Eigen::VectorXd::Zero(n), q = Eigen::VectorXd::Zero(n);
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < N; ++i) {
    if (zone[i] == kInside) {
      g_inside += pb.Z.row(i).transpose();
    } else if (zone[i] == kOnMargin) {
      G.selfadjointView<Eigen::Lower>().rankUpdate(pb.Z.row(i).transpose());
      q += pb.Z.row(i).transpose() * (1.0 - margins[i]);
    }
  }
  G = G.selfadjointView<Eigen::Lower>();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(G);
  const Eigen::VectorXd& lambda = eig.eigenvalues();
  const Eigen::MatrixXd& V = eig.eigenvectors();
  const double threshold = 1e-11 * std::max(lambda.maxCoeff(), 0.0);
  // Range of Z_M' (constrained directions) and its complement (free directions).
  int rank = 0;
  for (int k = 0; k < n; ++k) rank += lambda[k] > threshold && lambda[k] > 0.0;
  const auto range = V.rightCols(rank);
  const auto free = V.leftCols(n - rank);
  const Eigen::ArrayXd inv_lambda = 1.0 / lambda.tail(rank).array();
  auto pinv_G = [&](const Eigen::VectorXd& r) -> Eigen::VectorXd {
    return range * (inv_lambda * (range.transpose() * r).array()).matrix();
  };
  theta_out = theta + pinv_G(q);
  if (n - rank > 0) {
    // Stationarity in the free directions: F' (P theta - c g_inside) = 0, P = diag(1, .., 1, 0).
    Eigen::VectorXd Ptheta = theta_out;
    Ptheta[d] = 0.0;
    const Eigen::MatrixXd PF = free.topRows(d);
    const Eigen::MatrixXd A = PF.transpose() * PF;
    const Eigen::VectorXd r = free.transpose() * (c * g_inside - Ptheta);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigA(A);
    const double thrA = 1e-11 * std::max(eigA.eigenvalues().maxCoeff(), 0.0);
    Eigen::VectorXd beta = Eigen::VectorXd::Zero(n - rank);
    for (int k = 0; k < n - rank; ++k) {
      const double l = eigA.eigenvalues()[k];
      if (l > thrA && l > 0.0) {
        beta += eigA.eigenvectors().col(k) * (eigA.eigenvectors().col(k).dot(r) / l);
      }
    }
    theta_out += free * beta;
  }
  // Multipliers of the margin set: the minimum-norm solution of Z_M' lambda = P theta - c g.
  Eigen::VectorXd residual = theta_out;
  residual[d] = 0.0;
  residual -= c * g_inside;
  const Eigen::VectorXd u = pinv_G(residual);
  alpha_out.resize(N);
  for (int i = 0; i < N; ++i) {
    const double a = zone[i] == kInside ? c : zone[i] == kOnMargin ? pb.Z.row(i).dot(u) : 0.0;
    alpha_out[i] = std::clamp(a, 0.0, c);
  }
  return theta_out.allFinite() && alpha_out.allFinite();
}

}  // namespace wam::svm::detail
