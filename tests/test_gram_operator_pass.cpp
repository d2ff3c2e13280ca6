#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <random>
#include <stdexcept>
#include <thread>

#include "pca/gram_operator_pass.hpp"
#include "pca/normal_sampler.hpp"

using wam::pca::GramOperatorPass;
using wam::pca::RowBlockSource;
using wam::pca::RowMajorMatrixXf;

namespace {

RowMajorMatrixXf gaussian(Eigen::Index rows, Eigen::Index cols, std::uint64_t seed) {
  wam::NormalSampler sampler(seed);
  RowMajorMatrixXf a(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index j = 0; j < cols; ++j) a(i, j) = static_cast<float>(sampler.normal());
  return a;
}

// A thread-safe source of random scheduling delays: mostly nothing, sometimes a yield, now and
// then a sleep long enough for the peer thread to run far ahead (or be descheduled meanwhile).
class Jitter {
 public:
  explicit Jitter(std::uint64_t seed) : engine_(seed) {}
  void operator()() {
    unsigned r;
    {
      std::lock_guard lock(mutex_);
      r = static_cast<unsigned>(engine_());
    }
    switch (r % 16) {
      case 0: std::this_thread::sleep_for(std::chrono::microseconds(r % 300)); break;
      case 1: case 2: case 3: std::this_thread::yield(); break;
      default: break;
    }
  }

 private:
  std::mutex mutex_;
  std::mt19937_64 engine_;
};

// Blocks of uneven size (1 row to several row panels) whose next block is prepared by whichever
// thread the consumer lets run prepare_next, with random delays around every step of the
// hand-over; optionally the preparation of one block fails.
class JitteringSource final : public RowBlockSource {
 public:
  JitteringSource(const RowMajorMatrixXf& a, Jitter& jitter, std::uint64_t seed, Eigen::Index failing_block = -1)
      : a_(a), jitter_(jitter), failing_block_(failing_block) {
    std::mt19937_64 engine(seed);
    for (Eigen::Index first = 0; first < a.rows();) {
      const auto pick = engine() % 8;
      const Eigen::Index size = pick < 5 ? 1 + Eigen::Index(engine() % 3) : pick < 7 ? 1 + Eigen::Index(engine() % 64) : 300 + Eigen::Index(engine() % 400);
      starts_.push_back(first);
      first = std::min(a.rows(), first + size);
    }
    starts_.push_back(a.rows());
  }
  Eigen::Index rows() const override { return a_.rows(); }
  Eigen::Index cols() const override { return a_.cols(); }
  void for_each_block(const BlockVisitor& visit) const override {
    for_each_block_with_prefetch([&](const auto& block, const auto& prepare_next) {
      visit(block);
      if (prepare_next) prepare_next();
    });
  }
  void for_each_block_with_prefetch(const PrefetchVisitor& visit) const override {
    const auto blocks = static_cast<Eigen::Index>(starts_.size()) - 1;
    RowMajorMatrixXf current = block(0), next;
    for (Eigen::Index b = 0; b < blocks; ++b) {
      std::atomic<int> prepared{0};
      std::function<void()> prepare_next;
      if (b + 1 < blocks) prepare_next = [&, b] {
          if (prepared.fetch_add(1) != 0) throw std::logic_error("prepare_next called twice");
          jitter_();
          if (b + 1 == failing_block_) throw std::runtime_error("block unreadable");
          next = block(b + 1);
          jitter_();
        };
      jitter_();
      visit(current, prepare_next);
      jitter_();
      if (prepare_next && prepared == 0) prepare_next();
      current.swap(next);
    }
  }

 private:
  RowMajorMatrixXf block(Eigen::Index b) const { return a_.middleRows(starts_[b], starts_[b + 1] - starts_[b]); }
  const RowMajorMatrixXf& a_;
  Jitter& jitter_;
  Eigen::Index failing_block_;
  std::vector<Eigen::Index> starts_;
};

// Fails the whole test executable (a hang cannot be unwound) when `work` makes no progress.
class HangWatchdog {
 public:
  explicit HangWatchdog(std::chrono::seconds limit)
      : thread_([this, limit] {
          std::unique_lock lock(mutex_);
          long seen = -1;
          while (!done_) {
            if (!changed_.wait_for(lock, limit, [&] { return done_ || progress_ != seen; })) {
              std::fprintf(stderr, "HangWatchdog: no progress for %lld s after %ld steps: deadlock\n",
                           static_cast<long long>(limit.count()), progress_);
              std::fflush(stderr);
              std::_Exit(3);
            }
            seen = progress_;
          }
        }) {}
  ~HangWatchdog() {
    {
      std::lock_guard lock(mutex_);
      done_ = true;
    }
    changed_.notify_all();
    thread_.join();
  }
  void step() {
    {
      std::lock_guard lock(mutex_);
      ++progress_;
    }
    changed_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  long progress_ = 0;
  bool done_ = false;
  std::thread thread_;
};

Eigen::MatrixXd reference_gram(const RowMajorMatrixXf& a, const Eigen::MatrixXd& q, double* squared_norm) {
  GramOperatorPass pass(a.cols(), q.cols(), 1);
  Eigen::MatrixXd w(a.cols(), q.cols());
  pass.apply(wam::pca::MatrixRowBlockSource(a, 1 << 20), q, w, squared_norm);
  return w;
}

}  // namespace

TEST_CASE("GramOperatorPass: W = A'A Q for any blocks and threads, bitwise", "[gram]") {
  const RowMajorMatrixXf a = gaussian(700, 300, 1);  // two column panels
  const Eigen::MatrixXd q = gaussian(300, 5, 2).cast<double>();
  double reference_norm = 0.0;
  const Eigen::MatrixXd reference = reference_gram(a, q, &reference_norm);
  const Eigen::MatrixXd exact = a.cast<double>().transpose() * (a.cast<double>() * q);
  CHECK((reference - exact).norm() < 1e-3 * exact.norm());
  Jitter jitter(3);
  for (const int threads : {1, 2, 3}) {
    GramOperatorPass pass(a.cols(), q.cols(), threads);
    Eigen::MatrixXd w(a.cols(), q.cols());
    double norm = 0.0;
    CHECK(pass.apply(JitteringSource(a, jitter, 4), q, w, &norm) == a.rows());
    // The blocks are one sequence: a block size other than the reference's changes the rounding of
    // the double sums across blocks, never their dependence on the threads.
    Eigen::MatrixXd single(a.cols(), q.cols());
    double single_norm = 0.0;
    GramOperatorPass(a.cols(), q.cols(), 1).apply(JitteringSource(a, jitter, 4), q, single, &single_norm);
    CHECK(w == single);
    CHECK(norm == single_norm);
    CHECK((w - reference).norm() < 1e-5 * reference.norm());
    CHECK(pass.apply(wam::pca::MatrixRowBlockSource(a, 1 << 20), q, w, &norm) == a.rows());
    CHECK(w == reference);
    CHECK(norm == reference_norm);
  }
}

// Issue 12, item 4: `basis --memory 1` with 2 threads deadlocked under load. Hundreds of passes of
// one-row (and some multi-panel) blocks with random delays at every step of the hand-over between
// the calling thread and the workers, including preparations that fail.
TEST_CASE("GramOperatorPass never deadlocks under random scheduling delays", "[gram][stress]") {
  HangWatchdog watchdog(std::chrono::seconds(20));
  const RowMajorMatrixXf a = gaussian(2000, 300, 5);
  const Eigen::MatrixXd q = gaussian(300, 3, 6).cast<double>();
  Jitter jitter(7);
  std::mt19937_64 engine(8);
  int failures = 0;
  for (int run = 0; run < 300; ++run) {
    const int threads = 2 + run % 3;
    GramOperatorPass pass(a.cols(), q.cols(), threads);
    const auto rows = static_cast<Eigen::Index>(1 + engine() % 200);
    const RowMajorMatrixXf part = a.topRows(rows);
    const bool fail = run % 7 == 3;
    const JitteringSource source(part, jitter, engine(), fail ? Eigen::Index(1 + engine() % 4) : -1);
    Eigen::MatrixXd w(a.cols(), q.cols()), single(a.cols(), q.cols());
    for (int repeat = 0; repeat < 2; ++repeat) {
      try {
        pass.apply(source, q, w, nullptr);
      } catch (const std::runtime_error& error) {
        ++failures;
        REQUIRE(std::string(error.what()) == "block unreadable");
      }
      watchdog.step();
    }
    if (!fail) {
      GramOperatorPass(a.cols(), q.cols(), 1).apply(source, q, single, nullptr);
      REQUIRE(w == single);
    }
  }
  CHECK(failures > 0);
}
