#pragma once
// The top-k eigenpairs of a small dense symmetric positive semi-definite matrix (a Gram matrix of a
// few dozen rows). Up to kDenseEigenRows rows Eigen's SelfAdjointEigenSolver (all pairs) is the
// fastest; above, Spectra's implicitly restarted Lanczos (SymEigsSolver) finds the top k about three
// times faster at 60 rows (~100 us against ~300 us), and the dense solver remains the fallback when
// Lanczos does not converge, throws, returns pairs that are not orthonormal eigenpairs (it can break
// down on rank-deficient input and still report success) or the top k are not all clearly non-zero,
// so that degenerate cases always take the one well-tested path.
#include <Eigen/Dense>

namespace wam::pca {

inline constexpr Eigen::Index kDenseEigenRows = 40;

struct TopEigenpairs {
  Eigen::VectorXd values;   // min(k, n), descending
  Eigen::MatrixXd vectors;  // n x min(k, n), unit columns
  double next_value = 0.0;  // the (k+1)-th eigenvalue (0 where n <= k): the gap after the k-th
};

// gram: n x n, lower triangle used (the upper one is overwritten). `floor`: eigenvalues at or below
// it count as numerically zero.
TopEigenpairs top_eigenpairs(Eigen::Ref<Eigen::MatrixXd> gram, Eigen::Index k, double floor);

}  // namespace wam::pca
