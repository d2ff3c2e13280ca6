#include "wamsep/task_grouping.hpp"

#include <algorithm>
#include <limits>
#include <fmt/format.h>
#include <map>

#include "wamsep/error.hpp"

namespace wam::analysis {

LinkRule parse_link_rule(const std::string& text) {
  if (text == "significant") return LinkRule::significant;
  if (text == "threshold") return LinkRule::threshold;
  throw ParameterError(Parameter::link_rule,
                       fmt::format("'{}' is not a grouping rule; expected significant (default) or threshold", text));
}

const char* link_rule_name(LinkRule rule) { return rule == LinkRule::significant ? "significant" : "threshold"; }

TaskGroupSet group_tasks(const Eigen::MatrixXd& pooled, double threshold, const Eigen::MatrixXd* q, double alpha) {
  const int K = static_cast<int>(pooled.rows());
  std::vector<std::vector<int>> clusters;
  for (int i = 0; i < K; ++i) clusters.push_back({i});
  const auto significant = [&](int i, int j) { return q == nullptr || std::max((*q)(i, j), (*q)(j, i)) <= alpha; };
  auto linkage = [&](const std::vector<int>& a, const std::vector<int>& b) {
    double worst = 0;
    for (int i : a)
      for (int j : b) worst = std::max(worst, std::max(pooled(i, j), pooled(j, i)));
    return worst;
  };
  auto linked = [&](const std::vector<int>& a, const std::vector<int>& b) {
    for (int i : a)
      for (int j : b)
        if (!significant(i, j)) return false;
    return true;
  };
  auto separable = [&](const std::vector<int>& cluster) {
    for (int i : cluster)
      if (pooled(i, i) > threshold || !significant(i, i)) return false;
    return true;
  };
  while (true) {
    double best = std::numeric_limits<double>::infinity();
    std::size_t best_a = 0, best_b = 0;
    for (std::size_t a = 0; a < clusters.size(); ++a)
      for (std::size_t b = a + 1; b < clusters.size(); ++b) {
        if (!separable(clusters[a]) || !separable(clusters[b]) || !linked(clusters[a], clusters[b])) continue;
        const double d = linkage(clusters[a], clusters[b]);
        if (d < best) best = d, best_a = a, best_b = b;
      }
    if (best_b == 0 || !(best <= threshold)) break;  // no pair left (best_b > best_a once one is found), or none close enough
    clusters[best_a].insert(clusters[best_a].end(), clusters[best_b].begin(), clusters[best_b].end());
    std::sort(clusters[best_a].begin(), clusters[best_a].end());
    clusters.erase(clusters.begin() + static_cast<std::ptrdiff_t>(best_b));
  }
  std::sort(clusters.begin(), clusters.end());
  TaskGroupSet set;
  set.groups = clusters;
  for (const auto& group : clusters) {
    int source = group.front();
    double best_mean = std::numeric_limits<double>::infinity();
    for (int candidate : group) {
      double sum = 0;
      for (int other : group)
        if (other != candidate) sum += pooled(candidate, other);
      const double mean = group.size() > 1 ? sum / static_cast<double>(group.size() - 1) : pooled(candidate, candidate);
      // Ties: the lower own loss, then the lower index.
      if (mean < best_mean || (mean == best_mean && pooled(candidate, candidate) < pooled(source, source))) {
        best_mean = mean;
        source = candidate;
      }
    }
    set.sources.push_back(source);
    set.max_within.push_back(group.size() > 1 ? linkage(group, group) : pooled(group.front(), group.front()));
  }
  return set;
}

std::vector<int> group_labels(const TaskGroupSet& set, int tasks) {
  std::vector<int> labels(static_cast<std::size_t>(tasks), -1);
  for (std::size_t g = 0; g < set.groups.size(); ++g)
    for (int task : set.groups[g]) labels[static_cast<std::size_t>(task)] = static_cast<int>(g);
  return labels;
}

double adjusted_rand_index(const std::vector<int>& a, const std::vector<int>& b) {
  const auto n = static_cast<double>(a.size());
  std::map<std::pair<int, int>, double> joint;
  std::map<int, double> rows, cols;
  for (std::size_t i = 0; i < a.size(); ++i) ++joint[{a[i], b[i]}], ++rows[a[i]], ++cols[b[i]];
  auto choose2 = [](double x) { return x * (x - 1) / 2; };
  double index = 0, sum_rows = 0, sum_cols = 0;
  for (const auto& [key, count] : joint) index += choose2(count);
  for (const auto& [key, count] : rows) sum_rows += choose2(count);
  for (const auto& [key, count] : cols) sum_cols += choose2(count);
  const double expected = sum_rows * sum_cols / choose2(n);
  const double maximum = 0.5 * (sum_rows + sum_cols);
  if (maximum == expected) return 1.0;  // both partitions trivial and equal in shape
  return (index - expected) / (maximum - expected);
}

}  // namespace wam::analysis
