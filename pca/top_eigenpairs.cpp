#include "pca/top_eigenpairs.hpp"

#include <Spectra/SymEigsSolver.h>
#include <algorithm>

namespace wam::pca {
namespace {

// y = G x for the full symmetric G: a plain GEMV beats a selfadjoint product at this size.
struct DenseProduct {
  using Scalar = double;
  const Eigen::Ref<Eigen::MatrixXd>& g;
  Eigen::Index rows() const { return g.rows(); }
  Eigen::Index cols() const { return g.cols(); }
  void perform_op(const double* x, double* y) const {
    Eigen::Map<Eigen::VectorXd>(y, g.rows()).noalias() = g * Eigen::Map<const Eigen::VectorXd>(x, g.cols());
  }
};

TopEigenpairs dense(const Eigen::Ref<Eigen::MatrixXd>& gram, Eigen::Index k) {
  thread_local Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver;  // reused: no fresh pages per call
  solver.compute(gram);  // lower triangle; eigenvalues ascending
  const Eigen::Index n = gram.rows(), count = std::min(k, n);
  TopEigenpairs top{Eigen::VectorXd(count), Eigen::MatrixXd(n, count)};
  for (Eigen::Index i = 0; i < count; ++i) {
    top.values(i) = solver.eigenvalues()(n - 1 - i);
    top.vectors.col(i) = solver.eigenvectors().col(n - 1 - i);
  }
  return top;
}

}  // namespace

TopEigenpairs top_eigenpairs(Eigen::Ref<Eigen::MatrixXd> gram, Eigen::Index k, double floor) {
  const Eigen::Index n = gram.rows();
  if (n == 0) return {Eigen::VectorXd(0), Eigen::MatrixXd(0, 0)};
  if (n <= kDenseEigenRows || k + 2 > n) return dense(gram, k);
  gram.triangularView<Eigen::StrictlyUpper>() = gram.transpose();
  DenseProduct product{gram};
  Spectra::SymEigsSolver<DenseProduct> lanczos(product, k, std::min<Eigen::Index>(n, 2 * k + 6));
  lanczos.init();  // Spectra's fixed-seed start vector: deterministic
  lanczos.compute(Spectra::SortRule::LargestAlge, 1000, 1e-12);
  if (lanczos.info() != Spectra::CompInfo::Successful || lanczos.eigenvalues().size() != k ||
      !(lanczos.eigenvalues()(k - 1) > floor))
    return dense(gram, k);
  return {lanczos.eigenvalues(), lanczos.eigenvectors()};
}

}  // namespace wam::pca
