#pragma once
// The matrix-free route of top_directions for many rows: the top-k eigenpairs of the D x D
// covariance A = X_c' X_c (X_c = X - 1 m', or X itself) by a block Krylov method that only applies
// A to blocks of vectors (kernels::covariance_product, one pass over the float rows per block),
// so that its cost is linear in P * D, against P^2 * D for the P x P Gram matrix. Everything in
// double, deterministic (a fixed start block, a fixed order of every sum).
#include <Eigen/Dense>
#include <functional>

#include "pca/small_matrix_kernels.hpp"

namespace wam::pca {

struct KrylovEigenpairs {
  Eigen::VectorXd values;   // min(k, D), descending
  Eigen::MatrixXd vectors;  // D x values.size(), orthonormal
  bool converged = false;   // every returned pair has ||A v - theta v|| <= kKrylovResidual * max(theta, floor)
  int products = 0;         // columns A was applied to
  // The (k+1)-th Ritz value of the final basis (0 where the basis holds k vectors or fewer): a lower
  // bound of the (k+1)-th eigenvalue (Cauchy interlacing), so k's gap from it is an upper bound.
  double next_value = 0.0;
  double next_residual = 0.0;  // ||A y - theta y|| of that (k+1)-th Ritz pair (0 where there is none)
  double residual_norm = 0.0;  // ||A V - V diag(values)||_F over the returned pairs
};

// Asked, where the residual certificate holds, whether the pairs may stop there: the factor by
// which the residuals must still shrink (<= 1: stop). top_directions' loss certificate.
using KrylovCertificate = std::function<double(const KrylovEigenpairs&)>;

// Relative residual r at which a Ritz pair (theta, v) counts as converged: an eigenvalue lies within
// r theta of theta (so sigma within r / 2, relative), and where theta is apart from the rest of the
// spectrum by a relative gap g, v is within r / g of its eigenvector in angle: at the gap of 1e-3 in
// sigma where the tests start to compare subspaces (2e-3 in lambda), 1.5e-5, against their 1.4e-4.
inline constexpr double kKrylovResidual = 3e-8;
inline constexpr int kMaxKrylovProducts = 2000;

// hint (may be null): a vector the top eigenvectors are expected near (the mean difference of an
// uncentred PCA), used as the first start vector. floor: eigenvalues at or below it are numerically
// zero (their pairs need a residual of kKrylovResidual * floor only). Gives up (converged = false)
// once the products would exceed max_products, also early, where the residuals' rate of decrease
// over the last blocks predicts that; the caller then takes an explicit route.
// certify (may be null): where the residual certificate holds it is asked whether to stop; a factor
// f > 1 tightens the residual target to 1 / (2 f) of what it was and the iteration goes on.
KrylovEigenpairs top_covariance_eigenpairs(const kernels::FloatRows& x, const double* mean, Eigen::Index k,
                                           const double* hint, double floor, int max_products,
                                           const KrylovCertificate* certify = nullptr);

}  // namespace wam::pca
