#pragma once
// One streaming pass of W = A'A Q over a RowBlockSource, in float32 GEMMs per block with the
// result accumulated in double across blocks. State is O(cols x width) (plus one block's A Q),
// never O(rows); buffers are allocated once and reused for every block and pass.
//
// threads > 1 split each block into fixed panels (rows for Y = B Q, columns of A for B'Y), whose
// shapes depend only on the block, never on the thread count, and each entry of W is updated by
// one panel per block in block order: the result is bitwise identical for any thread count.
//
// Work is claimed, never handed out: the calling thread publishes a block, prepares the source's
// next block (RowBlockSource::for_each_block_with_prefetch) and then takes whatever panels are
// left; workers take panels while they happen to run. A worker that is descheduled (other
// processes on the cores) delays a block only by the one panel it holds, never by having to
// arrive anywhere: the caller alone can finish every block, and a worker leaves the last panel
// of each phase to it. Every wait blocks on a condition variable; nothing spins. Workers start with
// the first block that has a panel for them.
#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "wamsep/row_block_source.hpp"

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
  struct Panel {
    bool of_rows;  // true: rows of Y = B Q; false: columns of A for W += B'Y
    Eigen::Index index;
  };

  // Scales a block whose values would overflow or underflow the float32 products (see the .cpp),
  // then process_rows.
  void process_block(const Eigen::Ref<const RowMajorMatrixXf>& block, const std::function<void()>& prepare_next);
  // W += factor B'B Q and the squared norm += factor |B|_F^2 for the rows B.
  void process_rows(const Eigen::Ref<const RowMajorMatrixXf>& block, const std::function<void()>& prepare_next, double factor);
  void worker_loop(int thread);
  // Under the lock: whether a panel of the current block may start now, and claiming it.
  bool can_claim(bool by_worker) const;
  Panel claim();
  bool block_finished() const;
  // Runs a claimed panel without the lock (the lock is held on entry and on return).
  void run(Panel panel, int thread, std::unique_lock<std::mutex>& lock);
  void compute(Panel panel, int thread);
  void record_error(std::exception_ptr error);  // under the lock; the first one is kept

  Eigen::Index cols_, max_width_;
  int threads_;
  // The current pass (set by apply before any block) and block (published under mutex_).
  Eigen::Index width_ = 0;
  Eigen::MatrixXf q_;       // cols x max_width (leading width columns used)
  std::vector<float> y_;    // block rows x width, row-major
  std::vector<float> z_;    // per thread: column panel x width
  std::vector<double> panel_norms_;
  Eigen::Ref<Eigen::MatrixXd>* w_ = nullptr;
  bool with_norm_ = false;
  double factor_ = 1.0;     // the current rows' scale factor for W (process_rows)
  RowMajorMatrixXf scaled_; // a scaled chunk of a block (process_block), allocated on first need
  double squared_norm_ = 0.0;

  std::mutex mutex_;
  std::condition_variable workers_wake_;  // a panel may be claimed, or stop_
  std::condition_variable caller_wake_;   // a panel may be claimed, or the block is finished
  const Eigen::Ref<const RowMajorMatrixXf>* block_ = nullptr;  // null: no block published
  Eigen::Index row_panels_ = 0, col_panels_ = 0;
  Eigen::Index next_row_panel_ = 0, next_col_panel_ = 0, rows_done_ = 0, cols_done_ = 0;
  int running_ = 0;  // panels claimed and not yet finished
  int idle_workers_ = 0;
  bool caller_waiting_ = false;
  std::exception_ptr error_;
  bool stop_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace wam::pca
