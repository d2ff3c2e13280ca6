#pragma once
// Groups of tasks that share a representation of a perturbation, from the pairwise matrix of
// pooled hinge losses: complete-linkage clustering cut at a threshold, so that every pair inside
// a group has a pooled loss at or below it, and a source task per group.
#include <Eigen/Dense>
#include <string>
#include <vector>

namespace wam::analysis {

// The default threshold on the pooled hinge loss (0 = separable, ~1 = not). Pairs that share a
// direction pool to nearly the loss of each task alone (close to 0 where separable); pairs that
// do not stay near or above 0.5, since only one task's points can be separated along any one
// direction. 0.25 sits halfway, with margin on both sides (README.md, "Task groups").
inline constexpr double kDefaultGroupThreshold = 0.25;

struct TaskGroupSet {
  std::vector<std::vector<int>> groups;  // task positions, each sorted; groups ordered by first member
  std::vector<int> sources;              // per group: the member with the lowest mean pooled loss to the others
  std::vector<double> max_within;        // per group: the largest pooled loss inside it (complete linkage)
};

// How two tasks come to share a group (README.md, "Task groups").
enum class LinkRule {
  significant,  // default: pooled loss <= threshold AND its q-value <= alpha (beats its own chance level)
  threshold,    // the loss alone: pooled loss <= threshold
};
LinkRule parse_link_rule(const std::string& text);  // throws ParameterError (Parameter::link_rule)
const char* link_rule_name(LinkRule rule);

// pooled: K x K symmetric, pooled(i, i) = task i's own loss. Tasks whose own loss exceeds the
// threshold (or, given q, whose own q exceeds alpha) are not separable on their own and stay
// singletons; given q (K x K q-values of the pooled losses), two groups merge only if every pair
// across them has q <= alpha. Deterministic: ties merge the pair with the lowest indices first.
TaskGroupSet group_tasks(const Eigen::MatrixXd& pooled, double threshold = kDefaultGroupThreshold,
                         const Eigen::MatrixXd* q = nullptr, double alpha = 0.05);

// Adjusted Rand index between two labelings (1 = identical partitions).
double adjusted_rand_index(const std::vector<int>& a, const std::vector<int>& b);

// Per-task group label (index into groups) for a TaskGroupSet over K tasks.
std::vector<int> group_labels(const TaskGroupSet& set, int tasks);

}  // namespace wam::analysis
