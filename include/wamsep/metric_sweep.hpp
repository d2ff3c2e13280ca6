#pragma once
// Runs the separability metric for many task sets over every selected (layer, timestep), reading
// each (layer, timestep) slab of each task once for all the sets that use it, and overlapping the
// read of the next slab with the computation on the current one.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "wamsep/separability_metric.hpp"
#include "wamsep/dump_reader.hpp"
#include "wamsep/run_context.hpp"

namespace wam::analysis {

// A selected timestep matches a stored one within this relative difference (a float32 timestep
// stored as float64 matches its decimal text).
inline constexpr double kTimestepTolerance = 1e-6;

// One value, or an inclusive range of values, along a dump's axis. A single value must be stored;
// a range selects the stored values inside it and must hold at least one (layers 3, 7, 20, 25:
// between(20, 27) selects 20 and 25; 21 alone is refused).
struct IndexRange {
  int first = 0, last = 0;  // last == first: a single value

  IndexRange() = default;
  IndexRange(int value) : first(value), last(value) {}  // implicit: {3, 7} selects the values 3 and 7
  static IndexRange between(int first, int last) {
    IndexRange range(first);
    range.last = last;
    return range;
  }
  bool is_range() const { return last != first; }
};

// What a sweep reads. Layers, timesteps and timestep indices select in the order given; a value
// selected twice (by overlapping ranges) is read once.
struct SweepSelection {
  std::vector<std::string> perturbations;  // empty: all
  std::vector<std::string> tasks;          // empty: all
  std::vector<IndexRange> layers;          // real layer indices (values of /layers); empty: all
  std::vector<double> timesteps;           // timestep values, each within kTimestepTolerance; empty: all
  // Positions along /timesteps (0: the first stored), instead of values; at most one of
  // timesteps and timestep_indices may be given.
  std::vector<IndexRange> timestep_indices = {};
};

// The tasks of one (model, perturbation) that the selection keeps, in dump order.
struct TaskGroup {
  std::string model;
  std::string perturbation;
  std::vector<std::size_t> entries;     // indices into DumpSet::entries()
  std::vector<int> layer_positions;     // selected positions along the model's layer axis
  std::vector<int> timestep_positions;
  // Samples left out of every row (drop_non_finite_samples), aligned with `entries`; empty: none.
  std::vector<std::vector<std::int64_t>> dropped_pos, dropped_neg;
};

// Throws ParameterError (Parameter::selection_perturbations, _tasks, _layers, _timesteps,
// _timestep_indices) when a selected name or value is not in the dumps, a range holds none of a
// dump's values, or both timesteps and timestep_indices are given.
std::vector<TaskGroup> select_task_groups(const io::DumpSet& dumps, const SweepSelection& selection);

// Finds the samples of every entry that hold a non-finite value in any selected slab and records
// them in the groups, so that the sweeps leave them (and the pairs that use them) out of every row.
// Returns how many samples it dropped; throws InputError when a task would be left without a pos
// sample, a neg sample or a pair.
std::int64_t drop_non_finite_samples(const io::DumpSet& dumps, std::vector<TaskGroup>& groups);

// A set of tasks (entry indices) measured together: one task, or a pair pooled together.
struct TaskSet {
  std::size_t group = 0;              // index into the groups passed to run_metric_sweep
  std::vector<std::size_t> entries;
};

// One set per task of every group, in the groups' order: what `separability` measures.
std::vector<TaskSet> single_task_sets(const std::vector<TaskGroup>& groups);

// results[set][layer_position_index * T_selected + timestep_position_index]
struct SweepResults {
  std::vector<std::vector<MetricResult>> results;
};

// Throws ParameterError when check_metric_options refuses `options`, and InputError naming the
// task when a held-out loss is asked for (options.chance.cv_folds > 0) and a set has fewer than 2
// pairs to use. `context`: the threads, the progress in cells, and the ranks of a distributed job.
SweepResults run_metric_sweep(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups, const std::vector<TaskSet>& sets,
                              const MetricOptions& options, const RunContext& context);
// The same in this process alone: RunContext{threads, progress}.
SweepResults run_metric_sweep(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                              const std::vector<TaskSet>& sets, const MetricOptions& options, int threads,
                              const std::function<void(std::int64_t, std::int64_t)>& progress = {});

}  // namespace wam::analysis
