#include "pca/gram_operator_pass.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "pca/small_matrix_kernels.hpp"

namespace wam::pca {
namespace {
// Panel shapes: large enough for GEMM efficiency, small enough to balance a few threads.
constexpr Eigen::Index kRowPanel = 256;  // rows of a block per task computing Y = B Q
constexpr Eigen::Index kColPanel = 256;  // columns of A per task computing B' Y

Eigen::Index panels(Eigen::Index size, Eigen::Index panel) { return (size + panel - 1) / panel; }

// A block whose largest |value| m has its binary exponent e (m = f 2^e, f in [0.5, 1)) outside
// [kMinExponent, kMaxExponent] is multiplied by 2^-e before the float32 products (exact: a power of
// two) and its products by 2^2e after them, in double. Inside that range B'B Q stays below
// rows sqrt(D) 2^64, far from float32's 2^128 for any block, and m^2 above 2^-64, far from its
// subnormals at 2^-126. Unscaled, the products overflow to inf from |values| of about 1e17 to 1e19
// (with the block's rows and D) and lose their digits below about 1e-19, where the separability
// metric's products in double do not: scaled, a basis is the same for any finite activations. The
// scan for m costs one read of the block per pass; blocks inside the range are processed as before,
// bit for bit.
constexpr int kMaxExponent = 32, kMinExponent = -31;
// Rows per scaled copy: a block that needs scaling is copied and processed in chunks of this many
// rows (the chunks' sizes depend only on the block's, so results stay the same for any thread count).
constexpr Eigen::Index kScaledRows = 1024;
}  // namespace

GramOperatorPass::GramOperatorPass(Eigen::Index cols, Eigen::Index max_width, int threads)
    : cols_(cols),
      max_width_(max_width),
      threads_(std::max(1, threads)),
      q_(cols, max_width),
      z_(static_cast<std::size_t>(std::max(1, threads) * kColPanel * max_width)) {}

GramOperatorPass::~GramOperatorPass() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  workers_wake_.notify_all();
  for (auto& worker : workers_) worker.join();
}

void GramOperatorPass::worker_loop(int thread) {
  std::unique_lock lock(mutex_);
  for (;;) {
    ++idle_workers_;
    workers_wake_.wait(lock, [&] { return stop_ || can_claim(true); });
    --idle_workers_;
    if (stop_) return;
    run(claim(), thread, lock);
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
  const float largest = block.cwiseAbs().maxCoeff();
  int exponent = 0;
  if (std::isfinite(largest) && largest > 0) std::frexp(largest, &exponent);
  if (exponent >= kMinExponent && exponent <= kMaxExponent) {  // also a zero or non-finite block: as it is
    process_rows(block, prepare_next, 1.0);
    return;
  }
  const double down = std::ldexp(1.0, -exponent), up = std::ldexp(1.0, 2 * exponent);
  if (scaled_.rows() == 0) scaled_.resize(std::min(kScaledRows, block.rows()), cols_);
  for (Eigen::Index first = 0; first < block.rows(); first += kScaledRows) {
    const Eigen::Index count = std::min(kScaledRows, block.rows() - first);
    if (scaled_.rows() < count) scaled_.resize(count, cols_);
    scaled_.topRows(count) = (block.middleRows(first, count).cast<double>() * down).cast<float>();
    process_rows(scaled_.topRows(count), first == 0 ? prepare_next : std::function<void()>{}, up);
  }
}

void GramOperatorPass::process_rows(const Eigen::Ref<const RowMajorMatrixXf>& block, const std::function<void()>& prepare_next,
                                    double factor) {
  const std::size_t y_size = static_cast<std::size_t>(block.rows() * width_);
  if (y_.size() < y_size) y_.resize(y_size);  // only for the first (or a larger) block
  const Eigen::Index row_panels = panels(block.rows(), kRowPanel);
  if (panel_norms_.size() < static_cast<std::size_t>(row_panels)) panel_norms_.resize(row_panels);

  std::unique_lock lock(mutex_);
  block_ = &block;
  row_panels_ = row_panels;
  col_panels_ = panels(cols_, kColPanel);
  next_row_panel_ = next_col_panel_ = rows_done_ = cols_done_ = 0;
  factor_ = factor;
  error_ = nullptr;
  // Workers start with the first block that has a panel for them: a pass whose blocks the caller
  // finishes alone (one panel per phase) starts none, so it never waits, at the end, to join a
  // thread that other processes keep off the cores (one such join per basis cost a time slice).
  if (workers_.empty() && threads_ > 1 && can_claim(true))
    for (int t = 1; t < threads_; ++t) workers_.emplace_back([this, t] { worker_loop(t); });
  if (idle_workers_ > 0 && can_claim(true)) workers_wake_.notify_all();
  // The next block's preparation is the caller's: it is the one thread sure to be running now,
  // and the workers start on the panels meanwhile.
  if (prepare_next) {
    lock.unlock();
    std::exception_ptr error;
    try {
      prepare_next();
    } catch (...) {
      error = std::current_exception();
    }
    lock.lock();
    if (error) record_error(error);
  }
  for (;;) {
    if (can_claim(false)) {
      run(claim(), 0, lock);
      continue;
    }
    if (block_finished()) break;
    caller_waiting_ = true;
    caller_wake_.wait(lock);
    caller_waiting_ = false;
  }
  block_ = nullptr;
  const std::exception_ptr error = error_;
  lock.unlock();
  if (error) std::rethrow_exception(error);
  if (with_norm_)  // in panel order: the same sum for any thread count
    for (Eigen::Index p = 0; p < row_panels; ++p) squared_norm_ += factor * panel_norms_[p];
}

bool GramOperatorPass::can_claim(bool by_worker) const {
  if (!block_ || error_) return false;
  // A worker leaves the last panel of a phase to the caller, who has to be running to finish the
  // block anyway: so the caller never waits at a phase's end for a worker that took its last panel
  // and was then descheduled, and blocks of one panel per phase wake no worker at all.
  const Eigen::Index keep = by_worker ? 1 : 0;
  if (next_row_panel_ < row_panels_) return row_panels_ - next_row_panel_ > keep;
  return rows_done_ == row_panels_ && col_panels_ - next_col_panel_ > keep;
}

GramOperatorPass::Panel GramOperatorPass::claim() {
  ++running_;
  if (next_row_panel_ < row_panels_) return {true, next_row_panel_++};
  return {false, next_col_panel_++};
}

bool GramOperatorPass::block_finished() const {
  return running_ == 0 && (error_ || cols_done_ == col_panels_);
}

void GramOperatorPass::record_error(std::exception_ptr error) {
  if (!error_) error_ = std::move(error);
}

void GramOperatorPass::run(Panel panel, int thread, std::unique_lock<std::mutex>& lock) {
  lock.unlock();
  std::exception_ptr error;
  try {
    compute(panel, thread);
  } catch (...) {
    error = std::current_exception();
  }
  lock.lock();
  --running_;
  if (error) record_error(error);
  (panel.of_rows ? rows_done_ : cols_done_) += 1;
  // Y complete: every column panel may start now.
  if (panel.of_rows && rows_done_ == row_panels_ && idle_workers_ > 0 && can_claim(true)) workers_wake_.notify_all();
  if (caller_waiting_ && (can_claim(false) || block_finished())) caller_wake_.notify_one();
}

void GramOperatorPass::compute(Panel panel, int thread) {
  const auto& block = *block_;
  const Eigen::Index rows = block.rows();
  Eigen::Map<RowMajorMatrixXf> y(y_.data(), rows, width_);
  const auto q = q_.leftCols(width_);
  if (panel.of_rows) {  // Y = B Q for this panel's rows
    const Eigen::Index first = panel.index * kRowPanel, count = std::min(kRowPanel, rows - first);
    y.middleRows(first, count).noalias() = block.middleRows(first, count) * q;
    if (with_norm_) {
      double sum = 0.0;
      for (Eigen::Index i = first; i < first + count; ++i) sum += kernels::squared_norm(block.row(i).data(), cols_);
      panel_norms_[panel.index] = sum;
    }
    return;
  }
  // W += B' Y for this panel of A's columns: each row panel of W is touched by one task per block.
  Eigen::Map<Eigen::MatrixXf> z_all(z_.data() + static_cast<std::ptrdiff_t>(thread) * kColPanel * max_width_,
                                    kColPanel, width_);
  const Eigen::Index first = panel.index * kColPanel, count = std::min(kColPanel, cols_ - first);
  auto z = z_all.topRows(count);
  z.noalias() = block.middleCols(first, count).transpose() * y;
  if (factor_ == 1.0) w_->middleRows(first, count) += z.cast<double>();
  else w_->middleRows(first, count) += factor_ * z.cast<double>();
}

}  // namespace wam::pca
