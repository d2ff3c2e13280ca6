#pragma once
// run_metric_sweep (wamsep/metric_sweep.hpp) in its two steps: a plan, made and checked before
// any read, and its execution on the slab pipeline (analysis/slab_pipeline.hpp).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <utility>
#include <vector>

#include "wamsep/metric_sweep.hpp"

namespace wam::analysis {

class WorkSplit;  // analysis/work_split.hpp

// The samples of one entry that the rows use, and the pairs between them in that numbering.
struct UsedSamples {
  std::int64_t n_pos = 0, n_neg = 0;
  const std::vector<std::int64_t>* dropped_pos = nullptr;
  const std::vector<std::int64_t>* dropped_neg = nullptr;
  std::vector<std::pair<std::int64_t, std::int64_t>> pairs;
};

// Where each needed entry's pos and neg rows of one (layer, timestep) sit in a slab buffer, and,
// for an entry that several sets pool (pairwise), its contrastive rows, computed once per slab
// right after the read. An entry used by one set only (separability) gets none: its set computes
// them itself, in parallel with the others, instead of lengthening the one-at-a-time read.
struct SlabLayout {
  std::vector<std::size_t> pos_offset, neg_offset, differences_offset;  // by entry index
  std::vector<char> shared;                                              // by entry index
  std::size_t floats = 0;
};

// Which (entry, layer, timestep) slabs are read in which order, and which sets are computed on
// each. It points into the groups it was made from (their dropped samples): they must outlive it.
struct SweepPlan {
  // What one pipeline slab holds: some of a group's sets, the entries they read at one (layer,
  // timestep) and where those sit in a slab buffer. Where every entry serves one set only
  // (separability) each set is a unit of its own: buffers of one task instead of all tasks keep
  // the sweep's fresh memory small (first-touching a page costs ~11 us on the target machines).
  struct Unit {
    std::vector<std::size_t> sets, needed;  // set indices; the entries they read, sorted
    SlabLayout layout;
  };
  struct Group {
    std::vector<Unit> units;  // empty: no set of the group is measured
    std::int64_t dim = 0;
  };
  struct Slab {
    std::size_t group, unit, index;  // index: position in the group's (layer, timestep) grid
    std::pair<int, int> where;       // (layer position, timestep position)
  };
  std::vector<UsedSamples> used;            // by entry index
  std::vector<Group> groups;                // by task group
  std::vector<Slab> slabs;                  // in the order they are read: per group, layer, timestep, unit
  std::vector<std::size_t> items_per_slab;  // the sets computed on each slab (its unit's)
  std::size_t buffer_floats = 0;            // the largest slab's layout
  std::vector<std::size_t> cells;           // by set: the (layer, timestep) cells of its group
  std::vector<std::uint64_t> keys;          // by set: names the random streams of its null and folds

  const Unit& unit_of(const Slab& slab) const { return groups[slab.group].units[slab.unit]; }
};

// Throws InputError naming the task when a held-out loss is asked for (options.chance.cv_folds > 0)
// and a set has fewer than 2 pairs to use. Reads no values.
SweepPlan plan_metric_sweep(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                            const std::vector<TaskSet>& sets, const MetricOptions& options);

// Reads every slab of the plan once and measures its sets. `share`: only the slabs
// [share.first, share.second) of plan.slabs (one rank's; analysis/work_split.hpp), the other rows
// left default; progress then counts those.
SweepResults execute_metric_sweep(const SweepPlan& plan, const io::DumpSet& dumps, const std::vector<TaskSet>& sets,
                                  const MetricOptions& options, int threads,
                                  const std::function<void(std::int64_t, std::int64_t)>& progress = {},
                                  std::pair<std::size_t, std::size_t> share = {0, static_cast<std::size_t>(-1)});

// The same on every rank of a distributed job: each rank measures its share of the slabs, and the
// rows are gathered to every rank (analysis/distributed_sweep.cpp).
SweepResults execute_metric_sweep_distributed(const SweepPlan& plan, const io::DumpSet& dumps,
                                              const std::vector<TaskSet>& sets, const MetricOptions& options,
                                              int threads, const std::function<void(std::int64_t, std::int64_t)>& progress,
                                              const WorkSplit& split);

}  // namespace wam::analysis
