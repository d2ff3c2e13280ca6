#pragma once
// Runs a sweep over (layer, timestep) slabs on several threads without a pause at slab boundaries:
// one thread at a time reads slab s into buffer s % kBuffers, and every thread computes the items
// of the slabs already read, so that reading overlaps computing and the threads never wait for
// each other at the end of a slab. A buffer is read into again only once every item of its
// previous slab has finished.
//
// The steps in sequential order are: read slab 0, its items, read slab 1, its items, ... When a
// step throws, the error of the first failing step in that order is rethrown, whatever the thread
// timing: every step before it still runs, none after it starts.
#include <cstddef>
#include <functional>
#include <vector>

namespace wam::analysis {

struct SlabPipelineSteps {
  std::function<void(std::size_t slab, int buffer)> read;
  std::function<void(std::size_t slab, std::size_t item, int buffer, std::size_t worker)> compute;
  std::function<void(std::size_t slabs_done)> slab_done;  // optional; called one at a time
};

// Two: the next slab is read while this one is computed. A third buffer smoothed nothing measurable
// and cost its first touch (~1.2 ms per MB on the target machines, 20-40x the read into a touched
// buffer) and a third of the sweep's memory: bench/scaling.py at N = 1000, D = 2048 ran 5 % faster
// with two, in 21 % less peak RSS.
inline constexpr int kSlabPipelineBuffers = 2;

// items_per_slab[s] items in slab s; workers are numbered 0 .. threads - 1 (the caller is the last).
void run_slab_pipeline(const std::vector<std::size_t>& items_per_slab, int threads, const SlabPipelineSteps& steps);

}  // namespace wam::analysis
