#pragma once
// The task groups of every pairwise matrix of a run (groups, predict, analyze): complete-linkage
// groups of wamsep/task_grouping.hpp under a rule, the Benjamini-Hochberg q-values they use, and
// their agreement with the groups a synthetic dump planted.
#include <Eigen/Dense>
#include <optional>
#include <vector>

#include "wamsep/dump_reader.hpp"
#include "wamsep/metric_sweep.hpp"
#include "wamsep/pairwise.hpp"
#include "wamsep/steerability.hpp"
#include "wamsep/task_grouping.hpp"

namespace wam::analysis {

// How the groups are formed: the summary of each pair's [layer, timestep] grid, the largest loss
// inside a group, the link rule and its significance level. LinkRule::significant needs matrices
// with a null (has_null).
struct GroupingRule {
  PairSummary summary = PairSummary::best_cell;
  double threshold = kDefaultGroupThreshold;
  LinkRule link = LinkRule::significant;
  double alpha = 0.05;
};

struct MatrixGrouping {
  const PairwiseMatrix* matrix;  // points into the matrices grouped
  TaskGroupSet groups;
  Eigen::MatrixXd q;  // K x K Benjamini-Hochberg q-values of the summary's p-values (NaN: no null)
  std::optional<double> planted_ari;  // adjusted Rand index against the planted groups, when the dump has them
};

// One grouping per matrix; matrices[g] is the matrix of task_groups[g] (PairwiseRun::matrices).
std::vector<MatrixGrouping> group_matrices(const io::DumpSet& dumps, const std::vector<TaskGroup>& task_groups,
                                           const std::vector<PairwiseMatrix>& matrices, const GroupingRule& rule);
// The grouping of one matrix (no planted groups): what group_matrices does for each.
MatrixGrouping group_matrix(const PairwiseMatrix& matrix, const GroupingRule& rule);

// The pairwise matrices that a table of cases spells out (predict --cases, e.g. pairwise's
// OUT_pairs.csv, one row per (model, perturbation, task, task)): one per model x perturbation whose
// cases cover every pair of its tasks, the diagonal included, with the cases' losses as `summary`'s
// matrix, their p-values (has_null when every case has one) and pairs; tasks in first-seen order,
// so that the matrix and its groups are those of the run that wrote the table. A pair given both
// ways must have the same numbers (a pooled set has one loss). The cases of a model x perturbation
// that does not cover every pair are left in `partial`, as given: explicit source -> target groups.
struct CaseMatrices {
  std::vector<PairwiseMatrix> matrices;
  std::vector<SteeringCase> partial;
};
// Throws InputError naming the model, perturbation and tasks of a duplicated or asymmetric pair.
CaseMatrices matrices_from_cases(const std::vector<SteeringCase>& cases, PairSummary summary);

// Where to steer a group: per layer of the matrix, the worst (largest) over the group's members of
// the pooled loss source -> member, averaged over the timesteps; layers ordered by it (ties: the
// lower layer first). An empty list for a matrix without the [task, task, layer, timestep] array
// (one read from cases).
struct LayerLoss {
  int layer;
  double worst_member_loss;
};
std::vector<LayerLoss> group_layer_ranking(const PairwiseMatrix& matrix, const std::vector<int>& members, int source);

// The planted partition of a group's tasks (synthetic dumps: TaskEntry::truth_group), one label per
// entry; a task in no planted group is a group of its own. None when an entry does not record one.
std::optional<std::vector<int>> planted_labels(const io::DumpSet& dumps, const std::vector<std::size_t>& entries);

}  // namespace wam::analysis
