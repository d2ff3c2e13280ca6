#include "analysis/slab_pipeline.hpp"

#include <condition_variable>
#include <exception>
#include <limits>
#include <mutex>
#include <thread>

namespace wam::analysis {

void run_slab_pipeline(const std::vector<std::size_t>& items_per_slab, int threads, const SlabPipelineSteps& steps) {
  const std::size_t slabs = items_per_slab.size();
  // Sequential position of each step: read of slab s at first_key[s], its item i at first_key[s] + 1 + i.
  std::vector<std::size_t> first_key(slabs + 1, 0);
  for (std::size_t s = 0; s < slabs; ++s) first_key[s + 1] = first_key[s] + items_per_slab[s] + 1;

  std::mutex mutex;
  std::condition_variable changed;
  std::size_t next_read = 0, next_slab = 0, next_item = 0, in_progress = 0, slabs_done = 0;
  bool reading = false;
  std::vector<char> read_done(slabs, 0);
  std::vector<std::size_t> unfinished(items_per_slab);
  std::size_t error_key = std::numeric_limits<std::size_t>::max();
  std::exception_ptr error;
  const auto fail = [&](std::size_t key) {  // under the lock
    if (key < error_key) error_key = key, error = std::current_exception();
  };

  const auto work = [&](std::size_t worker) {
    std::unique_lock lock(mutex);
    for (;;) {
      while (next_slab < slabs && next_item >= items_per_slab[next_slab]) ++next_slab, next_item = 0;
      const bool buffer_free = next_read < static_cast<std::size_t>(kSlabPipelineBuffers) ||
                               (next_read < slabs && unfinished[next_read - kSlabPipelineBuffers] == 0);
      if (!reading && next_read < slabs && first_key[next_read] < error_key && buffer_free) {
        // Reading first keeps the buffers ahead of the computation.
        const std::size_t s = next_read++;
        reading = true;
        ++in_progress;
        lock.unlock();
        bool ok = true;
        try {
          steps.read(s, static_cast<int>(s % kSlabPipelineBuffers));
        } catch (...) {
          ok = false;
          lock.lock();
          fail(first_key[s]);
          lock.unlock();
        }
        lock.lock();
        read_done[s] = ok;
        reading = false;
        --in_progress;
        changed.notify_all();
        continue;
      }
      if (next_slab < slabs && read_done[next_slab] && first_key[next_slab] + 1 + next_item < error_key) {
        const std::size_t s = next_slab, i = next_item++;
        ++in_progress;
        lock.unlock();
        try {
          steps.compute(s, i, static_cast<int>(s % kSlabPipelineBuffers), worker);
        } catch (...) {
          lock.lock();
          fail(first_key[s] + 1 + i);
          lock.unlock();
        }
        lock.lock();
        if (--unfinished[s] == 0 && steps.slab_done) {
          try {
            steps.slab_done(++slabs_done);
          } catch (...) {
            fail(first_key[s + 1] - 1);
          }
        }
        --in_progress;
        changed.notify_all();
        continue;
      }
      if (in_progress == 0) {  // nothing can start now or later
        changed.notify_all();
        return;
      }
      changed.wait(lock);
    }
  };

  std::vector<std::thread> helpers;
  for (int w = 0; w + 1 < threads; ++w) helpers.emplace_back(work, static_cast<std::size_t>(w));
  work(static_cast<std::size_t>(std::max(1, threads) - 1));
  for (auto& helper : helpers) helper.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace wam::analysis
