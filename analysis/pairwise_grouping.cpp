#include "wamsep/pairwise_grouping.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <map>

#include "analysis/significance.hpp"
#include "wamsep/error.hpp"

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

MatrixGrouping group_matrix(const PairwiseMatrix& m, const GroupingRule& rule) {
  const bool significant = rule.link == LinkRule::significant;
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
  return {&m, group_tasks(m.summary(rule.summary), rule.threshold, significant ? &q : nullptr, rule.alpha), q, {}};
}

std::vector<MatrixGrouping> group_matrices(const io::DumpSet& dumps, const std::vector<TaskGroup>& task_groups,
                                           const std::vector<PairwiseMatrix>& matrices, const GroupingRule& rule) {
  std::vector<MatrixGrouping> out;
  for (std::size_t g = 0; g < matrices.size(); ++g) {
    auto grouping = group_matrix(matrices[g], rule);
    if (const auto planted = planted_labels(dumps, task_groups[g].entries))
      grouping.planted_ari = adjusted_rand_index(group_labels(grouping.groups, static_cast<int>(planted->size())), *planted);
    out.push_back(grouping);
  }
  return out;
}

namespace {

// The cases of one model x perturbation, and its tasks in first-seen order.
struct CaseBlock {
  std::string model, perturbation;
  std::vector<std::string> tasks;
  std::map<std::string, Eigen::Index> position;
  std::vector<const SteeringCase*> cases;
  Eigen::Index add_task(const std::string& task) {
    const auto [it, added] = position.emplace(task, static_cast<Eigen::Index>(tasks.size()));
    if (added) tasks.push_back(task);
    return it->second;
  }
};

bool same_number(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

// The block's matrix when its cases cover every pair of its tasks; nullopt otherwise.
std::optional<PairwiseMatrix> block_matrix(const CaseBlock& block, PairSummary summary) {
  const auto K = static_cast<Eigen::Index>(block.tasks.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Eigen::MatrixXd loss = Eigen::MatrixXd::Constant(K, K, nan), p = loss;
  Eigen::MatrixXi pairs = Eigen::MatrixXi::Constant(K, K, -1);
  Eigen::MatrixXi given = Eigen::MatrixXi::Zero(K, K);
  for (const auto* c : block.cases) {
    const Eigen::Index i = block.position.at(c->source_task), j = block.position.at(c->target_task);
    const auto where = [&] {
      return fmt::format("model '{}', perturbation '{}', tasks '{}' and '{}'", block.model, block.perturbation, c->source_task,
                         c->target_task);
    };
    if (given(i, j)) throw InputError(fmt::format("{}: the pair is given twice", where()));
    given(i, j) = 1;
    if (given(j, i) && i != j &&
        (loss(j, i) != c->hinge_loss || !same_number(p(j, i), c->p_value) || pairs(j, i) != c->n_pairs))
      throw InputError(fmt::format("{}: the two orders of the pair differ (hinge_loss {} and {}); a pooled pair has one loss",
                                   where(), loss(j, i), c->hinge_loss));
    loss(i, j) = loss(j, i) = c->hinge_loss;
    p(i, j) = p(j, i) = c->p_value;
    pairs(i, j) = pairs(j, i) = static_cast<int>(c->n_pairs);
  }
  for (Eigen::Index i = 0; i < K; ++i)
    for (Eigen::Index j = i; j < K; ++j)
      if (!given(i, j) && !given(j, i)) return std::nullopt;
  PairwiseMatrix m;
  m.model = block.model;
  m.perturbation = block.perturbation;
  m.tasks = block.tasks;
  m.n_pairs = pairs;
  m.has_null = !p.hasNaN();
  auto& values = summary == PairSummary::mean ? m.mean : summary == PairSummary::best_cell ? m.best_cell : m.best_layer;
  auto& p_values = summary == PairSummary::mean ? m.mean_p : summary == PairSummary::best_cell ? m.best_cell_p : m.best_layer_p;
  values = loss;
  p_values = m.has_null ? p : Eigen::MatrixXd::Ones(K, K);
  return m;
}

}  // namespace

CaseMatrices matrices_from_cases(const std::vector<SteeringCase>& cases, PairSummary summary) {
  std::vector<CaseBlock> blocks;
  for (const auto& c : cases) {
    auto it = std::find_if(blocks.begin(), blocks.end(),
                           [&](const CaseBlock& b) { return b.model == c.model && b.perturbation == c.perturbation; });
    if (it == blocks.end()) it = blocks.insert(blocks.end(), CaseBlock{c.model, c.perturbation, {}, {}, {}});
    it->add_task(c.source_task);
    it->add_task(c.target_task);
    it->cases.push_back(&c);
  }
  CaseMatrices out;
  for (const auto& block : blocks) {
    if (auto m = block_matrix(block, summary)) out.matrices.push_back(std::move(*m));
    else
      for (const auto* c : block.cases) out.partial.push_back(*c);
  }
  return out;
}

std::vector<LayerLoss> group_layer_ranking(const PairwiseMatrix& m, const std::vector<int>& members, int source) {
  const std::size_t K = m.tasks.size(), L = m.layers.size(), T = m.timesteps.size();
  if (m.hinge.size() != K * K * L * T || L == 0 || T == 0) return {};
  std::vector<LayerLoss> ranking;
  for (std::size_t l = 0; l < L; ++l) {
    double worst = 0;
    for (int member : members) {
      double sum = 0;
      for (std::size_t t = 0; t < T; ++t) sum += m.hinge[((static_cast<std::size_t>(source) * K + static_cast<std::size_t>(member)) * L + l) * T + t];
      worst = std::max(worst, sum / static_cast<double>(T));
    }
    ranking.push_back({m.layers[l], worst});
  }
  std::stable_sort(ranking.begin(), ranking.end(),
                   [](const LayerLoss& a, const LayerLoss& b) { return a.worst_member_loss < b.worst_member_loss; });
  return ranking;
}

}  // namespace wam::analysis
