#pragma once
// A matrix seen as a sequence of row blocks (the Spectra idea of an operation apart from the solver):
// in-memory matrices, HDF5 slabs and on-the-fly differences of two datasets all implement it.
#include <Eigen/Dense>
#include <functional>

#include "wamsep/matrix_types.hpp"

namespace wam::pca {

class RowBlockSource {
 public:
  using BlockVisitor = std::function<void(const Eigen::Ref<const RowMajorMatrixXf>& block)>;
  virtual ~RowBlockSource() = default;
  virtual Eigen::Index rows() const = 0;
  virtual Eigen::Index cols() const = 0;
  // Calls visit once per block, in row order, covering every row exactly once. A pass may be
  // repeated any number of times and must yield the same rows each time.
  virtual void for_each_block(const BlockVisitor& visit) const = 0;

  // The same pass for a consumer that computes on several threads and can give one of them the
  // source's own work of preparing the next block (reading it, say) instead of the source doing it
  // on a thread of its own beside the consumer's: visit gets prepare_next, which it calls once, on
  // any one thread, before it returns (the source calls it afterwards if visit did not). It is
  // empty where there is nothing to prepare. By default the pass is for_each_block's.
  using PrefetchVisitor = std::function<void(const Eigen::Ref<const RowMajorMatrixXf>& block,
                                             const std::function<void()>& prepare_next)>;
  virtual void for_each_block_with_prefetch(const PrefetchVisitor& visit) const {
    for_each_block([&](const Eigen::Ref<const RowMajorMatrixXf>& block) { visit(block, {}); });
  }
};

// Wraps an in-memory matrix, yielding blocks of at most block_rows rows.
class MatrixRowBlockSource final : public RowBlockSource {
 public:
  MatrixRowBlockSource(const Eigen::Ref<const RowMajorMatrixXf>& matrix, Eigen::Index block_rows = 4096)
      : matrix_(matrix), block_rows_(block_rows) {}
  Eigen::Index rows() const override { return matrix_.rows(); }
  Eigen::Index cols() const override { return matrix_.cols(); }
  void for_each_block(const BlockVisitor& visit) const override {
    for (Eigen::Index first = 0; first < matrix_.rows(); first += block_rows_)
      visit(matrix_.middleRows(first, std::min(block_rows_, matrix_.rows() - first)));
  }

 private:
  Eigen::Ref<const RowMajorMatrixXf> matrix_;
  Eigen::Index block_rows_;
};

}  // namespace wam::pca
