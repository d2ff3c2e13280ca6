#pragma once
// One streaming pass of W = A'A Q over a RowBlockSource, in float32 GEMMs per block with the
// result accumulated in double across blocks. State is O(cols x width) (plus one block's A Q),
// never O(rows); buffers are allocated once and reused for every block and pass.
//
// threads > 1 split each block into fixed panels (rows for Y = B Q, columns of A for B'Y), whose
// shapes depend only on the block, never on the thread count, and each entry of W is updated by
// one panel per block in block order: the result is bitwise identical for any thread count.
// The source's preparation of the next block (RowBlockSource::for_each_block_with_prefetch) is one
// more task of each block, taken by the first thread to start it, so that reading and computing
// share the threads instead of a reader thread competing with them for the cores.
#include <atomic>
#include <barrier>
#include <exception>
#include <functional>
#include <thread>
#include <vector>

#include "pca/row_block_source.hpp"

namespace wam::pca {

class GramOperatorPass {
 public:
  GramOperatorPass(Eigen::Index cols, Eigen::Index max_width, int threads);
  ~GramOperatorPass();
  GramOperatorPass(const GramOperatorPass&) = delete;
  GramOperatorPass& operator=(const GramOperatorPass&) = delete;

  // W = A'A Q (Q: cols x width, width <= max_width). If squared_norm is not null it receives
  // ||A||_F^2, accumulated in double. Returns the number of rows visited.
  Eigen::Index apply(const RowBlockSource& source, const Eigen::Ref<const Eigen::MatrixXd>& Q,
                     Eigen::Ref<Eigen::MatrixXd> W, double* squared_norm);

 private:
  void process_block(const Eigen::Ref<const RowMajorMatrixXf>& block, const std::function<void()>& prepare_next);
  void run_phases(int thread);  // the block's panel tasks, shared by all threads
  void worker_loop(int thread);

  Eigen::Index cols_, max_width_;
  int threads_;
  // The current pass and block, published to the workers by the start barrier.
  Eigen::Index width_ = 0;
  Eigen::MatrixXf q_;       // cols x max_width (leading width columns used)
  std::vector<float> y_;    // block rows x width, row-major
  std::vector<float> z_;    // per thread: column panel x width
  std::vector<double> panel_norms_;
  Eigen::Ref<Eigen::MatrixXd>* w_ = nullptr;
  const Eigen::Ref<const RowMajorMatrixXf>* block_ = nullptr;
  const std::function<void()>* prepare_next_ = nullptr;  // empty or null: nothing to prepare
  std::atomic<bool> prepare_claimed_{false};
  std::exception_ptr prepare_error_;
  bool with_norm_ = false;
  double squared_norm_ = 0.0;
  std::atomic<Eigen::Index> next_row_panel_{0}, next_col_panel_{0};
  std::barrier<> sync_;
  bool stop_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace wam::pca
