#include "pca/orthonormal_basis.hpp"

namespace wam::pca {
namespace {

// v -= V_prev (V_prev' v), twice: one round leaves O(eps * cond) components behind.
void project_out(const Eigen::Ref<const Eigen::MatrixXd>& basis, Eigen::Ref<Eigen::VectorXd> v) {
  if (basis.cols() == 0) return;
  for (int round = 0; round < 2; ++round) v.noalias() -= basis * (basis.transpose() * v);
}

}  // namespace

Eigen::Index orthonormalize_leading_columns(Eigen::MatrixXd& V, Eigen::Index count) {
  for (Eigen::Index c = 0; c < count; ++c) {
    const double before = V.col(c).norm();
    project_out(V.leftCols(c), V.col(c));
    const double after = V.col(c).norm();
    if (!(after > 1e-6 * before) || !(after > 0.0)) return c;
    V.col(c) /= after;
  }
  return count;
}

void complete_orthonormal_basis(Eigen::MatrixXd& V, Eigen::Index first_missing) {
  const Eigen::Index dim = V.rows();
  for (Eigen::Index c = first_missing; c < V.cols(); ++c) {
    const auto basis = V.leftCols(c);
    Eigen::Index best = 0;  // the least covered coordinate, first on ties
    if (c > 0) basis.rowwise().squaredNorm().minCoeff(&best);
    Eigen::VectorXd v = Eigen::VectorXd::Unit(dim, best);
    project_out(basis, v);
    V.col(c) = v / v.norm();  // norm^2 >= 1 - c/dim > 0 since c < dim
  }
}

void make_largest_component_positive(Eigen::Ref<Eigen::VectorXd> v) {
  if (v.size() == 0) return;
  Eigen::Index largest = 0;
  v.cwiseAbs().maxCoeff(&largest);
  if (v(largest) < 0.0) v = -v;
}

}  // namespace wam::pca
