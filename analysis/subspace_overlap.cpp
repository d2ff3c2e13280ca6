#include "analysis/subspace_overlap.hpp"

#include <stdexcept>

namespace wam::analysis {

Eigen::MatrixXd top_right_singular_vectors(const Eigen::MatrixXd& A, Eigen::Index r) {
  if (r < 1 || r > A.cols()) throw std::invalid_argument("top_right_singular_vectors: r must be 1 to the number of columns");
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  return svd.matrixV().leftCols(r);
}

Eigen::VectorXd principal_cosines(const Eigen::MatrixXd& Qa, const Eigen::MatrixXd& Qb) {
  if (Qa.rows() != Qb.rows() || Qa.cols() != Qb.cols() || Qa.cols() < 1)
    throw std::invalid_argument("principal_cosines: two bases of the same shape expected");
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(Qa.transpose() * Qb);
  return svd.singularValues().cwiseMin(1.0).cwiseMax(0.0);
}

double subspace_overlap(const Eigen::MatrixXd& Qa, const Eigen::MatrixXd& Qb) {
  return principal_cosines(Qa, Qb).squaredNorm() / static_cast<double>(Qa.cols());
}

}  // namespace wam::analysis
