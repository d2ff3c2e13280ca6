#pragma once
// Register-tiled kernels for row-major float rows (tens to thousands) x thousands of columns,
// accumulating in double. Eigen's GEMM/SYRK would need a double copy of the rows first (Eigen 3.4
// has no vectorised float->double cast) and pack their operands, so these read the float rows
// directly, eight columns at a time, written with GCC/Clang vector extensions so that -O2
// vectorises them.
#include <Eigen/Dense>
#include <vector>

#include "wamsep/matrix_types.hpp"

namespace wam::pca::kernels {

// Float rows as the kernels read them: row i starts at table[i].
struct FloatRows {
  const float* const* table;
  Eigen::Index rows, cols;
  const float* row(Eigen::Index i) const { return table[i]; }
};

inline FloatRows float_rows(const FloatRowTable& t) {
  return {t.rows.data(), static_cast<Eigen::Index>(t.rows.size()), t.cols};
}

// sum of data[i]^2 accumulated in double (products of floats are exact in double).
double squared_norm(const float* data, Eigen::Index count);

// mean (x.cols doubles) = the mean of the rows (zeros for a matrix without rows).
void row_mean(const FloatRows& x, double* mean);

// g (x.rows x x.rows, column-major, leading dimension ldg) = (X - 1 m')(X - 1 m')' with m = mean,
// or X X' if mean is null; only entries on and below the diagonal are written. `copy` holds the
// rows converted to double where they are few enough (reused between calls; any contents).
void gram_lower(const FloatRows& x, const double* mean, double* g, Eigen::Index ldg, std::vector<double>& copy);

// out (x.cols x width, column-major) = X' w, for w (x.rows x width) column-major.
void multiply_transposed(const FloatRows& x, const double* w, Eigen::Index width, double* out);

// out (x.rows x width, column-major, leading dimension ldo) = X v, for v (x.cols x width) column-major
// with leading dimension ldv.
void multiply(const FloatRows& x, const double* v, Eigen::Index ldv, Eigen::Index width, double* out,
              Eigen::Index ldo);

// out (x.cols x width, column-major, leading dimension ldo) = X_c' X_c v, X_c = X - 1 m' with m = mean
// (or X itself if mean is null), for v (x.cols x width) column-major with leading dimension ldv:
// one pass over the rows, four at a time (each tile's dot products, then its rank-4 update), in a
// fixed order. The matrix-free route of top_directions applies it (pca/block_krylov.cpp).
void covariance_product(const FloatRows& x, const double* mean, const double* v, Eigen::Index ldv, Eigen::Index width,
                        double* out, Eigen::Index ldo);

// sum over the rows of |x_r - m|^2 (|x_r|^2 if mean is null), accumulated in double.
double centred_squared_norm(const FloatRows& x, const double* mean);

}  // namespace wam::pca::kernels
