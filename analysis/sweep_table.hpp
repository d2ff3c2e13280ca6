#pragma once
// Turns sweep results into result tables (one row per task set x layer x timestep), the HDF5
// arrays behind the paper's Fig. 2 (projected points, labels), and per-set summaries.
#include <string>
#include <vector>

#include "wamsep/metric_sweep.hpp"
#include "analysis/column_table.hpp"
#include "io/result_table.hpp"

namespace wam::analysis {

// "task_0" for a single task, "task_0+task_2" for a pooled pair.
std::string task_set_name(const io::DumpSet& dumps, const TaskSet& set);

// The task columns of a table: `task` (separability: one task per set) or `task_a`, `task_b`
// (pairwise: a pair pooled, or a task alone with task_b = task_a).
enum class TaskColumns { single, pair };

// One row of a sweep table: a (task set, layer, timestep) cell and its result. The binding's
// separability() fills only result, pairing and the q-value (no cell: no identity columns).
struct SweepRow {
  const MetricResult* result = nullptr;
  const std::string *model = nullptr, *perturbation = nullptr, *task_a = nullptr, *task_b = nullptr;
  std::string pairing;  // the set's pairing rules, '+'-joined
  std::int64_t layer = 0;
  double timestep = 0;
  double q_value = 0;  // Benjamini-Hochberg over the table's rows
  bool beats_chance = false;
};
// The schema of a sweep table's rows (the columns of OUT.csv, OUT.h5 /rows and the binding's
// dicts), in their order: with `identity`, the cell's model, perturbation, task(s), layer and
// timestep first; then the metric's columns; with a null, its columns; with CV, the held-out loss.
// Last, in every row, the paired-contrast statistics (contrast_norm .. contrast_note).
TableSchema<SweepRow> sweep_row_schema(TaskColumns columns, bool identity, bool null, bool held_out);

// With a null: also null, null_hinge_median, null_hinge_q05, p_value, q_value (Benjamini-Hochberg
// over every row of the table) and beats_chance (q_value <= alpha); with CV: cv_hinge_loss, cv_accuracy.
io::ResultTable sweep_table(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                            const std::vector<TaskSet>& sets, const SweepResults& results, double alpha, TaskColumns columns);
bool has_null(const SweepResults& results);
bool has_held_out_loss(const SweepResults& results);

// points [rows_total, k] float32, labels [rows_total], point_offsets [rows + 1] (row r owns
// points[point_offsets[r] : point_offsets[r + 1]]), in the table's row order; with a null,
// null_hinge [rows, K] (and null_labels when kept); with keep_folds, cv_fold [rows_total].
std::vector<io::Array> sweep_point_arrays(const SweepResults& results, bool keep_folds = false);

// Fig. 2 of the paper per task set: first, best and final block (hinge loss averaged over the
// selected timesteps) and the single best (layer, timestep).
struct SetSummary {
  std::string model, perturbation, task;
  double first = 0, best_block = 0, final = 0, best = 0;
  int first_layer = 0, best_block_layer = 0, final_layer = 0, best_layer = 0;
  double best_timestep = 0;
  std::int64_t converged = 0, rows = 0;
  // With a null: the median over cells of each cell's null median, the median of the best-of-cells
  // null (what picking the best cell reaches by chance), and the family-wise p-values of the best
  // cell and of the best block against the best of the same relabellings over all cells / blocks.
  bool has_null = false;
  double chance_cell = 0, chance_best = 0, best_p_fwe = 1, best_block_p_fwe = 1;
  double mean_p = 1;  // the p-value of the mean over all cells

};
std::vector<SetSummary> summarize_sets(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                                       const std::vector<TaskSet>& sets, const SweepResults& results);
io::ResultTable summary_table(const std::vector<SetSummary>& summaries);

}  // namespace wam::analysis
