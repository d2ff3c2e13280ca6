#pragma once
// Turns sweep results into result tables (one row per task set x layer x timestep), the HDF5
// arrays behind the paper's Fig. 2 (projected points, labels), and per-set summaries.
#include <string>
#include <vector>

#include "analysis/metric_sweep.hpp"
#include "io/result_table.hpp"

namespace wam::analysis {

// "task_0" for a single task, "task_0+task_2" for a pooled pair.
std::string task_set_name(const io::DumpSet& dumps, const TaskSet& set);

io::ResultTable sweep_table(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                            const std::vector<TaskSet>& sets, const SweepResults& results);

// points [rows_total, k] float32, labels [rows_total], point_offsets [rows + 1] (row r owns
// points[point_offsets[r] : point_offsets[r + 1]]), in the table's row order.
std::vector<io::Array> sweep_point_arrays(const SweepResults& results);

// Fig. 2 of the paper per task set: first, best and final block (hinge loss averaged over the
// selected timesteps) and the single best (layer, timestep).
struct SetSummary {
  std::string model, perturbation, task;
  double first = 0, best_block = 0, final = 0, best = 0;
  int first_layer = 0, best_block_layer = 0, final_layer = 0, best_layer = 0;
  double best_timestep = 0;
  std::int64_t converged = 0, rows = 0;
};
std::vector<SetSummary> summarize_sets(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                                       const std::vector<TaskSet>& sets, const SweepResults& results);
io::ResultTable summary_table(const std::vector<SetSummary>& summaries);

}  // namespace wam::analysis
