#include "wamsep/pairwise_grouping.hpp"

#include <algorithm>
#include <limits>

#include "analysis/significance.hpp"

namespace wam::analysis {

std::optional<std::vector<int>> planted_labels(const io::DumpSet& dumps, const std::vector<std::size_t>& entries) {
  int next_label = 0;  // past every planted group: the labels of the tasks in none
  for (std::size_t e : entries) {
    const auto truth = dumps.entries()[e].truth_group;
    if (truth < -1) return std::nullopt;  // not stored (io: -2)
    next_label = std::max(next_label, static_cast<int>(truth) + 1);
  }
  std::vector<int> labels;
  for (std::size_t e : entries) {
    const auto truth = dumps.entries()[e].truth_group;
    labels.push_back(truth >= 0 ? static_cast<int>(truth) : next_label++);
  }
  return labels;
}

std::vector<MatrixGrouping> group_matrices(const io::DumpSet& dumps, const std::vector<TaskGroup>& task_groups,
                                           const std::vector<PairwiseMatrix>& matrices, const GroupingRule& rule) {
  const bool significant = rule.link == LinkRule::significant;
  std::vector<MatrixGrouping> out;
  for (std::size_t g = 0; g < matrices.size(); ++g) {
    const auto& m = matrices[g];
    const auto K = static_cast<Eigen::Index>(m.tasks.size());
    // Benjamini-Hochberg over the distinct sets of the matrix: the K tasks and the K (K - 1) / 2 pairs.
    Eigen::MatrixXd q = Eigen::MatrixXd::Constant(K, K, std::numeric_limits<double>::quiet_NaN());
    if (m.has_null) {
      std::vector<double> p;
      for (Eigen::Index i = 0; i < K; ++i)
        for (Eigen::Index j = i; j < K; ++j) p.push_back(m.summary_p(rule.summary)(i, j));
      const auto adjusted = benjamini_hochberg(p);
      std::size_t next = 0;
      for (Eigen::Index i = 0; i < K; ++i)
        for (Eigen::Index j = i; j < K; ++j) q(i, j) = q(j, i) = adjusted[next++];
    }
    MatrixGrouping grouping{&m, group_tasks(m.summary(rule.summary), rule.threshold, significant ? &q : nullptr, rule.alpha), q, {}};
    if (const auto planted = planted_labels(dumps, task_groups[g].entries))
      grouping.planted_ari = adjusted_rand_index(group_labels(grouping.groups, static_cast<int>(planted->size())), *planted);
    out.push_back(grouping);
  }
  return out;
}

}  // namespace wam::analysis
