#include "pca/top_eigenpairs.hpp"

#include <Spectra/SymEigsSolver.h>
#include <algorithm>
#include <cmath>
#include <exception>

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
  if (n > k) top.next_value = solver.eigenvalues()(n - 1 - k);
  return top;
}

// The (k+1)-th eigenvalue where Lanczos gave the top k: a second Lanczos run for the top k + 1
// (the first run's pairs stay as they were, so the directions do not change), or the dense
// eigenvalues where that run cannot serve. Only the value is used: its accuracy (a residual of
// 1e-10 |lambda| bounds its error by that much) is far finer than the gaps it is compared with.
double next_eigenvalue(DenseProduct& product, const Eigen::Ref<Eigen::MatrixXd>& gram, Eigen::Index k) {
  const Eigen::Index n = gram.rows(), count = k + 1;
  if (count + 2 <= n) {
    Spectra::SymEigsSolver<DenseProduct> lanczos(product, count, std::min<Eigen::Index>(n, 2 * count + 6));
    try {
      lanczos.init();
      lanczos.compute(Spectra::SortRule::LargestAlge, 1000, 1e-10);
      if (lanczos.info() == Spectra::CompInfo::Successful && lanczos.eigenvalues().size() == count &&
          std::isfinite(lanczos.eigenvalues()(k)))
        return lanczos.eigenvalues()(k);
    } catch (const std::exception&) {
    }
  }
  thread_local Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> values_only;
  values_only.compute(gram, Eigen::EigenvaluesOnly);
  return values_only.eigenvalues()(n - 1 - k);
}

// Lanczos on (numerically) rank-deficient input can break down and still report success with
// Ritz pairs that are no eigenpairs at all (eigenvalues 1e24 times the trace were seen): accept
// its pairs only if they are orthonormal eigenpairs, within a bound far above the residuals of
// converged pairs (~1e-12 |lambda|) and far below any breakdown's.
bool are_eigenpairs(const Eigen::Ref<Eigen::MatrixXd>& gram, const Eigen::VectorXd& values, const Eigen::MatrixXd& vectors) {
  const double scale = gram.trace();  // >= the largest eigenvalue of a PSD matrix
  if (!values.allFinite() || !vectors.allFinite() || !(scale > 0.0) || !(values(0) <= scale * (1.0 + 1e-9))) return false;
  const Eigen::Index k = vectors.cols();
  if ((vectors.transpose() * vectors - Eigen::MatrixXd::Identity(k, k)).cwiseAbs().maxCoeff() > 1e-9) return false;
  const Eigen::MatrixXd residual = gram * vectors - vectors * values.asDiagonal();
  return residual.colwise().norm().maxCoeff() <= 1e-9 * scale;
}

}  // namespace

TopEigenpairs top_eigenpairs(Eigen::Ref<Eigen::MatrixXd> gram, Eigen::Index k, double floor) {
  const Eigen::Index n = gram.rows();
  if (n == 0) return {Eigen::VectorXd(0), Eigen::MatrixXd(0, 0)};
  if (n <= kDenseEigenRows || k + 2 > n) return dense(gram, k);
  gram.triangularView<Eigen::StrictlyUpper>() = gram.transpose();
  DenseProduct product{gram};
  Spectra::SymEigsSolver<DenseProduct> lanczos(product, k, std::min<Eigen::Index>(n, 2 * k + 6));
  // On (numerically) rank-deficient input Spectra can also throw, e.g. "TridiagEigen: eigen
  // decomposition failed" when a restart's tridiagonal matrix degenerates: fall back as on a bad status.
  try {
    lanczos.init();  // Spectra's fixed-seed start vector: deterministic
    lanczos.compute(Spectra::SortRule::LargestAlge, 1000, 1e-12);
  } catch (const std::exception&) {
    return dense(gram, k);
  }
  if (lanczos.info() != Spectra::CompInfo::Successful || lanczos.eigenvalues().size() != k ||
      !(lanczos.eigenvalues()(k - 1) > floor) || !are_eigenpairs(gram, lanczos.eigenvalues(), lanczos.eigenvectors()))
    return dense(gram, k);
  TopEigenpairs top{lanczos.eigenvalues(), lanczos.eigenvectors()};
  top.next_value = next_eigenvalue(product, gram, k);
  return top;
}

}  // namespace wam::pca
