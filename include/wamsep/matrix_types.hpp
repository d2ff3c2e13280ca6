#pragma once
// The row-major matrix types of the pca layer: contrastive rows and activation rows are stored one
// sample after another, so their natural layout is row-major.
#include <Eigen/Dense>
#include <vector>

namespace wam::pca {

using RowMajorMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Float rows that need not form one matrix: row i is `cols` floats from rows[i] (say, the contrastive
// rows of two tasks pooled together, each task's computed once per slab and shared by its pairs).
struct FloatRowTable {
  std::vector<const float*> rows;
  Eigen::Index cols = 0;

  template <class Derived>
  static FloatRowTable of(const Eigen::DenseBase<Derived>& m) {
    static_assert(Derived::IsRowMajor, "FloatRowTable::of: needs a row-major float matrix");
    FloatRowTable table{{}, m.cols()};
    table.rows.reserve(static_cast<std::size_t>(m.rows()));
    for (Eigen::Index i = 0; i < m.rows(); ++i) table.rows.push_back(m.derived().data() + i * m.derived().outerStride());
    return table;
  }
  // Appends `count` contiguous rows starting at `first`.
  void append(const float* first, Eigen::Index count) {
    for (Eigen::Index i = 0; i < count; ++i) rows.push_back(first + i * cols);
  }
};

}  // namespace wam::pca
