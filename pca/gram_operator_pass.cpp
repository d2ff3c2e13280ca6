#include "pca/gram_operator_pass.hpp"

#include <stdexcept>
#include <string>

#include "pca/small_matrix_kernels.hpp"

namespace wam::pca {
namespace {
// Panel shapes: large enough for GEMM efficiency, small enough to balance a few threads.
constexpr Eigen::Index kRowPanel = 256;  // rows of a block per task computing Y = B Q
constexpr Eigen::Index kColPanel = 256;  // columns of A per task computing B' Y

Eigen::Index panels(Eigen::Index size, Eigen::Index panel) { return (size + panel - 1) / panel; }
}  // namespace

GramOperatorPass::GramOperatorPass(Eigen::Index cols, Eigen::Index max_width, int threads)
    : cols_(cols),
      max_width_(max_width),
      threads_(std::max(1, threads)),
      q_(cols, max_width),
      z_(static_cast<std::size_t>(std::max(1, threads) * kColPanel * max_width)),
      sync_(std::max(1, threads)) {
  for (int t = 1; t < threads_; ++t) workers_.emplace_back([this, t] { worker_loop(t); });
}

GramOperatorPass::~GramOperatorPass() {
  if (workers_.empty()) return;
  stop_ = true;
  sync_.arrive_and_wait();
  for (auto& worker : workers_) worker.join();
}

void GramOperatorPass::worker_loop(int thread) {
  for (;;) {
    sync_.arrive_and_wait();  // a block is published (or stop_)
    if (stop_) return;
    run_phases(thread);
    sync_.arrive_and_wait();  // the block is done
  }
}

Eigen::Index GramOperatorPass::apply(const RowBlockSource& source, const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                     Eigen::Ref<Eigen::MatrixXd> W, double* squared_norm) {
  if (Q.rows() != cols_ || W.rows() != cols_ || Q.cols() > max_width_ || W.cols() != Q.cols())
    throw std::invalid_argument("GramOperatorPass::apply: shape mismatch");
  width_ = Q.cols();
  q_.leftCols(width_) = Q.cast<float>();
  W.setZero();
  w_ = &W;
  with_norm_ = squared_norm != nullptr;
  squared_norm_ = 0.0;
  Eigen::Index rows = 0;
  source.for_each_block_with_prefetch([&](const Eigen::Ref<const RowMajorMatrixXf>& block,
                                          const std::function<void()>& prepare_next) {
    process_block(block, prepare_next);
    rows += block.rows();
  });
  if (squared_norm) *squared_norm = squared_norm_;
  return rows;
}

void GramOperatorPass::process_block(const Eigen::Ref<const RowMajorMatrixXf>& block,
                                     const std::function<void()>& prepare_next) {
  if (block.cols() != cols_)
    throw std::invalid_argument("randomized_svd: a block has " + std::to_string(block.cols()) + " columns, expected " +
                                std::to_string(cols_));
  if (block.rows() == 0) {
    if (prepare_next) prepare_next();
    return;
  }
  const std::size_t y_size = static_cast<std::size_t>(block.rows() * width_);
  if (y_.size() < y_size) y_.resize(y_size);  // only for the first (or a larger) block
  const Eigen::Index row_panels = panels(block.rows(), kRowPanel);
  if (panel_norms_.size() < static_cast<std::size_t>(row_panels)) panel_norms_.resize(row_panels);
  block_ = &block;
  prepare_next_ = prepare_next ? &prepare_next : nullptr;
  prepare_claimed_ = false;
  prepare_error_ = nullptr;
  next_row_panel_ = 0;
  next_col_panel_ = 0;
  if (threads_ > 1) {
    sync_.arrive_and_wait();
    run_phases(0);
    sync_.arrive_and_wait();
  } else {
    run_phases(0);
  }
  prepare_next_ = nullptr;
  if (prepare_error_) std::rethrow_exception(prepare_error_);
  if (with_norm_)  // in panel order: the same sum for any thread count
    for (Eigen::Index p = 0; p < row_panels; ++p) squared_norm_ += panel_norms_[p];
}

void GramOperatorPass::run_phases(int thread) {
  const auto& block = *block_;
  const Eigen::Index rows = block.rows();
  Eigen::Map<RowMajorMatrixXf> y(y_.data(), rows, width_);
  const auto q = q_.leftCols(width_);

  // The next block's preparation, by the first thread here; the others start on the panels.
  if (prepare_next_ && !prepare_claimed_.exchange(true)) {
    try {
      (*prepare_next_)();
    } catch (...) {
      prepare_error_ = std::current_exception();
    }
  }

  // Phase 1: Y = B Q, by row panels.
  const Eigen::Index row_panels = panels(rows, kRowPanel);
  for (Eigen::Index p; (p = next_row_panel_.fetch_add(1)) < row_panels;) {
    const Eigen::Index first = p * kRowPanel, count = std::min(kRowPanel, rows - first);
    y.middleRows(first, count).noalias() = block.middleRows(first, count) * q;
    if (with_norm_) {
      double sum = 0.0;
      for (Eigen::Index i = first; i < first + count; ++i) sum += kernels::squared_norm(block.row(i).data(), cols_);
      panel_norms_[p] = sum;
    }
  }
  if (threads_ > 1) sync_.arrive_and_wait();  // Y is complete

  // Phase 2: W += B' Y, by panels of A's columns, each W row panel touched by one task.
  Eigen::Map<Eigen::MatrixXf> z_all(z_.data() + static_cast<std::ptrdiff_t>(thread) * kColPanel * max_width_,
                                    kColPanel, width_);
  const Eigen::Index col_panels = panels(cols_, kColPanel);
  for (Eigen::Index p; (p = next_col_panel_.fetch_add(1)) < col_panels;) {
    const Eigen::Index first = p * kColPanel, count = std::min(kColPanel, cols_ - first);
    auto z = z_all.topRows(count);
    z.noalias() = block.middleCols(first, count).transpose() * y;
    w_->middleRows(first, count) += z.cast<double>();
  }
}

}  // namespace wam::pca
