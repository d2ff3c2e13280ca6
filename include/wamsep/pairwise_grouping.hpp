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

// The planted partition of a group's tasks (synthetic dumps: TaskEntry::truth_group), one label per
// entry; a task in no planted group is a group of its own. None when an entry does not record one.
std::optional<std::vector<int>> planted_labels(const io::DumpSet& dumps, const std::vector<std::size_t>& entries);

}  // namespace wam::analysis
