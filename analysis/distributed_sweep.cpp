// The sweeps on the ranks of a distributed job: rank r reads and measures the slabs
// share_of(slabs, r, R) of the plan (contiguous, in the plan's order), and every rank gets every
// row back in that order. Each row is computed exactly as one process computes it (its random
// streams are named by its set and permutation index, never by who computes it), so the rows, and
// everything derived from them, do not depend on R.
#include <fmt/format.h>

#include "analysis/metric_sweep_plan.hpp"
#include "analysis/result_bytes.hpp"
#include "analysis/work_split.hpp"

namespace wam::analysis {

SweepResults execute_metric_sweep_distributed(const SweepPlan& plan, const io::DumpSet& dumps,
                                              const std::vector<TaskSet>& sets, const MetricOptions& options,
                                              int threads, const std::function<void(std::int64_t, std::int64_t)>& progress,
                                              const WorkSplit& split) {
  const auto mine = share_of(plan.slabs.size(), split.rank(), split.ranks());
  SweepResults out;
  try {
    out = execute_metric_sweep(plan, dumps, sets, options, threads, progress, mine);
  } catch (...) {
    split.own_share_failed();
    throw;
  }
  ByteWriter writer;
  for (std::size_t s = mine.first; s < mine.second; ++s) {
    const auto& slab = plan.slabs[s];
    for (std::size_t set : plan.unit_of(slab).sets) write_metric_result(writer, out.results[set][slab.index]);
  }
  const auto gathered = split.all_gather(writer.take());
  for (int rank = 0; rank < split.ranks(); ++rank) {
    if (rank == split.rank()) continue;
    const auto theirs = share_of(plan.slabs.size(), rank, split.ranks());
    ByteReader reader(gathered.at(static_cast<std::size_t>(rank)));
    for (std::size_t s = theirs.first; s < theirs.second; ++s) {
      const auto& slab = plan.slabs[s];
      for (std::size_t set : plan.unit_of(slab).sets) out.results[set][slab.index] = read_metric_result(reader);
    }
    if (!reader.done()) throw std::logic_error(fmt::format("sweep: rank {} sent more rows than its share", rank));
  }
  return out;
}

}  // namespace wam::analysis
