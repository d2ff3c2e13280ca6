// The slab pipeline: every item runs once after its slab's read, a buffer is never read into
// while an item of its previous slab runs, and the error reported is the first in sequential
// order for any thread count.
#include <catch2/catch.hpp>

#include <atomic>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "analysis/slab_pipeline.hpp"

using wam::analysis::kSlabPipelineBuffers;
using wam::analysis::run_slab_pipeline;
using wam::analysis::SlabPipelineSteps;

namespace {

struct Recorder {
  explicit Recorder(const std::vector<std::size_t>& items) : items(items), runs(items.size()) {
    for (std::size_t s = 0; s < items.size(); ++s) runs[s].assign(items[s], 0);
  }
  const std::vector<std::size_t>& items;
  std::mutex mutex;
  std::vector<std::vector<int>> runs;              // runs[slab][item]
  std::vector<long> buffer_slab = std::vector<long>(kSlabPipelineBuffers, -1);  // slab held by each buffer
  std::vector<int> buffer_users = std::vector<int>(kSlabPipelineBuffers, 0);
  std::vector<std::size_t> progress;
  bool violation = false;

  SlabPipelineSteps steps(long fail_read = -1, long fail_slab = -1, long fail_item = -1) {
    SlabPipelineSteps steps;
    steps.read = [this, fail_read](std::size_t s, int b) {
      std::lock_guard lock(mutex);
      if (buffer_users[b] != 0) violation = true;  // an item of the buffer's previous slab still runs
      if (static_cast<long>(s) == fail_read) throw std::runtime_error("read " + std::to_string(s));
      buffer_slab[b] = static_cast<long>(s);
    };
    steps.compute = [this, fail_slab, fail_item](std::size_t s, std::size_t i, int b, std::size_t) {
      {
        std::lock_guard lock(mutex);
        if (buffer_slab[b] != static_cast<long>(s)) violation = true;
        ++buffer_users[b];
        ++runs[s][i];
      }
      volatile double spin = 0;  // some work, so that threads interleave
      for (int k = 0; k < 2000 * static_cast<int>(1 + (s * 7 + i * 3) % 5); ++k) spin = spin + k;
      std::lock_guard lock(mutex);
      --buffer_users[b];
      if (static_cast<long>(s) == fail_slab && static_cast<long>(i) == fail_item)
        throw std::runtime_error("item " + std::to_string(s) + "." + std::to_string(i));
    };
    steps.slab_done = [this](std::size_t done) { progress.push_back(done); };
    return steps;
  }
};

std::string error_of(const std::vector<std::size_t>& items, int threads, long fail_read, long fail_slab, long fail_item) {
  Recorder recorder(items);
  try {
    run_slab_pipeline(items, threads, recorder.steps(fail_read, fail_slab, fail_item));
  } catch (const std::runtime_error& error) {
    return error.what();
  }
  return "none";
}

}  // namespace

TEST_CASE("slab pipeline runs every item once, after its read, without overwriting a busy buffer", "[pipeline]") {
  const std::vector<std::size_t> items = {3, 1, 7, 2, 5, 4, 1, 6, 3, 2, 8, 1};
  for (int threads : {1, 2, 4, 7}) {
    INFO("threads " << threads);
    Recorder recorder(items);
    run_slab_pipeline(items, threads, recorder.steps());
    CHECK_FALSE(recorder.violation);
    for (std::size_t s = 0; s < items.size(); ++s)
      for (std::size_t i = 0; i < items[s]; ++i) CHECK(recorder.runs[s][i] == 1);
    REQUIRE(recorder.progress.size() == items.size());
    for (std::size_t k = 0; k < items.size(); ++k) CHECK(recorder.progress[k] == k + 1);
  }
}

TEST_CASE("slab pipeline reports the first failing step in sequential order for any thread count", "[pipeline]") {
  const std::vector<std::size_t> items(10, 4);
  for (int threads : {1, 2, 4}) {
    INFO("threads " << threads);
    for (int repeat = 0; repeat < 20; ++repeat) {
      // A read ahead (slab 6) fails while an earlier item (slab 4) also fails: the item wins.
      CHECK(error_of(items, threads, 6, 4, 2) == "item 4.2");
      // The read of slab 3 precedes every item of slab 3 and later.
      CHECK(error_of(items, threads, 3, 5, 0) == "read 3");
      CHECK(error_of(items, threads, -1, 9, 3) == "item 9.3");
      CHECK(error_of(items, threads, 0, 0, 0) == "read 0");
    }
  }
  CHECK(error_of({}, 2, -1, -1, -1) == "none");
}
