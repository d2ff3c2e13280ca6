// Objective, dual certificate and the exact KKT polish of the rescaled SVM (scaled_problem.hpp;
// the polish itself: partition_polish.hpp).
#include "svm/scaled_problem.hpp"

#include "svm/partition_polish.hpp"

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
  alpha_out.resize(pb.N());
  return polish_partition<Eigen::Dynamic>(pb.Z, pb.c, theta, margins, zone, theta_out,
                                          alpha_out.data());
}

}  // namespace wam::svm::detail
