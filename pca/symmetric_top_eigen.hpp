#pragma once
// The few largest eigenpairs of a small dense symmetric matrix, exactly (to rounding), without
// computing the whole spectrum: Householder tridiagonalisation, bisection on Sturm counts for the
// eigenvalues, inverse iteration for the eigenvectors. On 30 x 30 with 3 pairs this is ~4x faster
// than Eigen::SelfAdjointEigenSolver, which dominated top_directions.
#include <Eigen/Dense>
#include <vector>

namespace wam::pca {

class SymmetricTopEigensolver {
 public:
  // Uses the lower triangle of a. count is clamped to a.rows().
  void compute(const Eigen::Ref<const Eigen::MatrixXd>& a, Eigen::Index count);
  const Eigen::VectorXd& eigenvalues() const { return values_; }   // descending
  const Eigen::MatrixXd& eigenvectors() const { return vectors_; }  // n x count, orthonormal
  // Number of eigenvalues strictly greater than x (exact Sturm count on the tridiagonal form).
  Eigen::Index count_greater(double x) const;

 private:
  typedef double Vec8d __attribute__((vector_size(64)));  // GCC/Clang vector extensions
  typedef long long Vec8l __attribute__((vector_size(64)));

  Eigen::Index count_less_scaled(double x) const;
  void count_less_scaled(const double* x, Eigen::Index shifts, Eigen::Index* counts) const;
  void bisect_largest_scaled(Eigen::Index count);
  void count_less_multi(Eigen::Index count);
  void inverse_iteration(double lambda, Eigen::Index column);
  void sort_descending();

  Eigen::Tridiagonalization<Eigen::MatrixXd> tridiagonal_;
  std::vector<double> diag_, offdiag_, offdiag_sq_;  // of T / scale_
  Eigen::Index size_ = 0;
  double scale_ = 0.0;
  double pivmin_ = 0.0;
  Eigen::VectorXd values_;
  Eigen::MatrixXd tridiagonal_vectors_;
  Eigen::MatrixXd vectors_;
  std::vector<double> lu_diag_, lu_super_, lu_super2_, lu_lower_, rhs_;
  std::vector<char> lu_swapped_;
  std::vector<double> lower_, upper_;
  std::vector<Vec8d> points_, sturm_multi_;
  std::vector<Vec8l> point_counts_;
  mutable std::vector<double> sturm_;
};

}  // namespace wam::pca
