#pragma once
// Register-tiled kernels for top_directions on a few dozen rows x thousands of columns of float
// data, accumulating in double. Eigen's GEMM/SYRK are slow at this shape (packing overhead, 30 rows
// < one micro-panel) and Eigen 3.4 has no vectorised float->double cast, so these read the float
// input directly, 8 rows at a time, written with GCC/Clang vector extensions so -O2 vectorises them.
#include <Eigen/Dense>
#include <vector>

namespace wam::pca::kernels {

// Row counts are padded to a multiple of 8; the kernels handle padded row counts up to
// kMaxTiledRows (beyond it Eigen's GEMM is efficient and top_directions uses it).
constexpr Eigen::Index kMaxTiledRows = 64;
inline Eigen::Index padded_rows(Eigen::Index rows) { return (rows + 7) / 8 * 8; }

// Columns of a column-major float matrix, each readable up to padded_rows(rows) entries: lanes past
// the last row read the start of the next column (finite for finite input; kernels ignore them or
// multiply them by zero weights), and the last few columns, where that would leave the matrix,
// come from a zero-padded copy in tail_storage.
class PaddedColumns {
 public:
  PaddedColumns(const Eigen::Ref<const Eigen::MatrixXf>& d, std::vector<float>& tail_storage);
  const float* column(Eigen::Index j) const {
    return j < tail_first_ ? data_ + j * stride_ : tail_ + (j - tail_first_) * ld_;
  }
  Eigen::Index rows() const { return rows_; }
  Eigen::Index cols() const { return cols_; }
  Eigen::Index ld() const { return ld_; }

 private:
  const float* data_;
  const float* tail_;
  Eigen::Index rows_, cols_, ld_, stride_, tail_first_;
};

// sum of data[i]^2 accumulated in double (products of floats are exact in double).
double squared_norm(const float* data, Eigen::Index count);

// means[j] = mean of column j, in double (0 for a matrix without rows).
void column_means(const PaddedColumns& d, double* means);

// g (ld x ld, column-major) = (X - 1 m')(X - 1 m')' with m = means, or X X' if means is null, on
// and below the diagonal in 8 x 8 blocks (other entries, and rows/columns >= rows, unspecified).
void gram_lower(const PaddedColumns& d, const double* means, double* g);

// out (cols x width, row-major) = X' w for w given as ld x width row-major with zero rows from
// d.rows() on; width is 4 or 8.
void multiply_transposed(const PaddedColumns& d, const double* w, Eigen::Index width, double* out);

}  // namespace wam::pca::kernels
