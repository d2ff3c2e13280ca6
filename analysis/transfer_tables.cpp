#include "analysis/transfer_tables.hpp"

#include <algorithm>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <map>

#include "analysis/column_table.hpp"
#include "analysis/significance.hpp"
#include "wamsep/task_grouping.hpp"

namespace wam::analysis {

std::vector<TransferRow> transfer_rows(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups, const PairwiseRun& run) {
  std::vector<TransferRow> rows;
  // The singleton set of every entry, for the tasks' own consistency.
  std::map<std::size_t, std::size_t> alone;
  for (std::size_t s = 0; s < run.sets.size(); ++s)
    if (run.sets[s].entries.size() == 1) alone[run.sets[s].entries.front()] = s;
  for (std::size_t s = 0; s < run.sets.size(); ++s) {
    const auto& set = run.sets[s];
    if (set.entries.size() != 2) continue;
    const auto& group = groups[set.group];
    const auto& file = dumps.file_of(dumps.entries()[set.entries.front()]);
    for (int direction = 0; direction < 2; ++direction) {
      const std::size_t source = set.entries[direction], target = set.entries[1 - direction];
      std::size_t cell = 0;
      for (int l : group.layer_positions)
        for (int t : group.timestep_positions) {
          const auto& result = run.results.results[s][cell];
          if (result.transfers.size() == 2) {
            TransferRow row{group.model, group.perturbation, dumps.entries()[source].task, dumps.entries()[target].task,
                            file.layers[l], file.timesteps[t], &result.transfers[static_cast<std::size_t>(direction)]};
            if (alone.count(source)) row.source_consistency = run.results.results[alone[source]][cell].contrast.observed.consistency;
            if (alone.count(target)) row.target_consistency = run.results.results[alone[target]][cell].contrast.observed.consistency;
            rows.push_back(std::move(row));
          }
          ++cell;
        }
    }
  }
  std::vector<double> p;
  for (const auto& r : rows) p.push_back(r.transfer->p_cosine);
  const auto q = benjamini_hochberg(p);
  for (std::size_t i = 0; i < rows.size(); ++i) rows[i].q_cosine = q[i];
  return rows;
}

std::vector<TransferLink> transfer_links(const std::vector<TransferRow>& rows, double alpha, double max_residual) {
  std::vector<TransferLink> links;
  std::map<std::tuple<std::string, std::string, std::string, std::string>, std::size_t> index;
  for (const auto& r : rows) {
    const auto key = std::make_tuple(r.model, r.perturbation, r.source, r.target);
    auto it = index.find(key);
    if (it == index.end()) {
      it = index.emplace(key, links.size()).first;
      links.push_back({r.model, r.perturbation, r.source, r.target});
      links.back().residual = 2;  // above any residual: the first cell replaces it
    }
    auto& link = links[it->second];
    const bool significant = r.q_cosine <= alpha;
    const bool had_significant = link.q_cosine <= alpha && link.residual <= 1;
    const bool better = significant != had_significant ? significant : r.transfer->residual < link.residual;
    if (!better) continue;
    link.layer = r.layer, link.timestep = r.timestep;
    link.cosine = r.transfer->cosine, link.norm_ratio = r.transfer->norm_ratio, link.gamma = r.transfer->gamma;
    link.residual = r.transfer->residual, link.residual_unit = r.transfer->residual_unit, link.q_cosine = r.q_cosine;
    link.links = significant && link.residual <= max_residual && link.cosine > 0;
  }
  return links;
}

std::vector<TransferGroup> transfer_groups(const std::vector<TransferLink>& links) {
  // Per (model, perturbation): tasks in first-seen order, a symmetric "distance": the worse residual
  // of the two directions where both link, 2 (never grouped) otherwise.
  std::vector<std::pair<std::string, std::string>> order;
  std::map<std::pair<std::string, std::string>, std::vector<const TransferLink*>> by_group;
  for (const auto& l : links) {
    const auto key = std::make_pair(l.model, l.perturbation);
    if (!by_group.count(key)) order.push_back(key);
    by_group[key].push_back(&l);
  }
  std::vector<TransferGroup> out;
  for (const auto& key : order) {
    std::vector<std::string> tasks;
    for (const auto* l : by_group[key])
      for (const auto* name : {&l->source, &l->target})
        if (std::find(tasks.begin(), tasks.end(), *name) == tasks.end()) tasks.push_back(*name);
    const auto K = static_cast<Eigen::Index>(tasks.size());
    auto position = [&](const std::string& t) { return static_cast<Eigen::Index>(std::find(tasks.begin(), tasks.end(), t) - tasks.begin()); };
    Eigen::MatrixXd residual = Eigen::MatrixXd::Constant(K, K, 2.0);
    residual.diagonal().setZero();
    Eigen::MatrixXd distance = residual;
    for (const auto* l : by_group[key]) residual(position(l->source), position(l->target)) = l->links ? l->residual : 2.0;
    for (Eigen::Index i = 0; i < K; ++i)
      for (Eigen::Index j = 0; j < K; ++j)
        if (i != j) distance(i, j) = std::max(residual(i, j), residual(j, i));
    const TaskGroupSet set = group_tasks(distance, 1.0);  // every link (<= its residual threshold) is < 1 < 2
    for (std::size_t g = 0; g < set.groups.size(); ++g) {
      TransferGroup group{key.first, key.second, {}, {}, 0};
      // The source: the member whose vector leaves the smallest worst residual on the others.
      int best = set.groups[g].front();
      double best_worst = 3;
      for (int a : set.groups[g]) {
        double worst = 0;
        for (int b : set.groups[g])
          if (a != b) worst = std::max(worst, residual(a, b));
        if (worst < best_worst) best_worst = worst, best = a;
      }
      group.source = tasks[static_cast<std::size_t>(best)];
      group.worst_residual = set.groups[g].size() > 1 ? best_worst : 0.0;
      for (int t : set.groups[g]) group.members.push_back(tasks[static_cast<std::size_t>(t)]);
      out.push_back(std::move(group));
    }
  }
  return out;
}

namespace {

using TransferColumn = ColumnSpec<TransferRow>;

const TableSchema<TransferRow>& transfer_schema() {
  static const TableSchema<TransferRow> schema{
      {"model", "the model", +[](const TransferRow& r) { return r.model; }},
      {"perturbation", "the perturbation", +[](const TransferRow& r) { return r.perturbation; }},
      {"source_task", "the task whose mean contrast m_a would steer", +[](const TransferRow& r) { return r.source; }},
      {"target_task", "the task steered with it", +[](const TransferRow& r) { return r.target; }},
      {"layer", "the layer", +[](const TransferRow& r) { return std::int64_t{r.layer}; }},
      {"timestep", "the timestep", +[](const TransferRow& r) { return r.timestep; }},
      {"cosine", "cos(m_a, m_b) of the two tasks' mean contrasts", +[](const TransferRow& r) { return r.transfer->cosine; }},
      {"norm_ratio", "|m_b| / |m_a|", +[](const TransferRow& r) { return r.transfer->norm_ratio; }},
      {"gamma_star", "the best scale of the source's vector for the target: m_a . m_b / |m_a|^2",
       +[](const TransferRow& r) { return r.transfer->gamma; }},
      {"residual", "|m_b - gamma_star m_a| / |m_b|: what the source's vector at its best scale leaves of the target's mean contrast",
       +[](const TransferRow& r) { return r.transfer->residual; }},
      {"residual_unit_gamma", "|m_b - m_a| / |m_b|: the same at gamma = 1 (the source's vector as it is; > 1 moves the target further)",
       +[](const TransferRow& r) { return r.transfer->residual_unit; }},
      {"p_cosine", "sign-flip p-value of the target's mean contrast along m_a (its d_k flipped: could they point along m_a this much by chance), with Hoeffding's bound",
       +[](const TransferRow& r) { return r.transfer->p_cosine; }},
      {"q_cosine", "Benjamini-Hochberg q-value of p_cosine over every row of this table", +[](const TransferRow& r) { return r.q_cosine; }},
      {"source_consistency", "the source task's own contrast_consistency at this cell", +[](const TransferRow& r) { return r.source_consistency; }},
      {"target_consistency", "the target task's own contrast_consistency at this cell", +[](const TransferRow& r) { return r.target_consistency; }},
      {"contrast_null", "the scheme of p_cosine: exact (2^N sign vectors, N <= 12) or sequential (Besag-Clifford)",
       +[](const TransferRow& r) { return std::string(flip_scheme_name(r.transfer->scheme)); }},
      {"contrast_flips", "sign vectors evaluated for p_cosine", +[](const TransferRow& r) { return r.transfer->flips; }},
      {"contrast_note", "none, or why the values are stated ones",
       +[](const TransferRow& r) { return r.transfer->note.empty() ? std::string("none") : r.transfer->note; }}};
  return schema;
}

}  // namespace

io::ResultTable transfer_table(const std::vector<TransferRow>& rows) { return build_table(transfer_schema(), rows); }

namespace {
const TransferLink* find_link(const std::vector<TransferLink>& links, const TransferGroup& g, const std::string& target) {
  for (const auto& l : links)
    if (l.model == g.model && l.perturbation == g.perturbation && l.source == g.source && l.target == target) return &l;
  return nullptr;
}
}  // namespace

io::ResultTable transfer_group_table(const std::vector<TransferGroup>& groups, const std::vector<TransferLink>& links) {
  std::vector<std::string> model, perturbation, task, source;
  std::vector<std::int64_t> index, size, layer;
  std::vector<double> timestep, residual, gamma, cosine, residual_unit;
  std::string last;
  std::int64_t k = 0;
  for (const auto& g : groups) {
    const std::string here = g.model + "\n" + g.perturbation;
    k = here == last ? k + 1 : 0;
    last = here;
    for (const auto& member : g.members) {
      const TransferLink* l = member == g.source ? nullptr : find_link(links, g, member);
      model.push_back(g.model), perturbation.push_back(g.perturbation), index.push_back(k), task.push_back(member);
      source.push_back(g.source), size.push_back(static_cast<std::int64_t>(g.members.size()));
      layer.push_back(l ? l->layer : -1), timestep.push_back(l ? l->timestep : 0.0);
      cosine.push_back(l ? l->cosine : 1.0), gamma.push_back(l ? l->gamma : 1.0);
      residual.push_back(l ? l->residual : 0.0), residual_unit.push_back(l ? l->residual_unit : 0.0);
    }
  }
  io::ResultTable table;
  table.add("model", "the model", model);
  table.add("perturbation", "the perturbation", perturbation);
  table.add("group", "the vector-transfer group's number within its model and perturbation (one row per member)", index);
  table.add("task", "a member task", task);
  table.add("source_task", "the member whose mean contrast serves the others best", source);
  table.add("size", "members of the group", size);
  table.add("layer", "the layer where the source's vector serves this member best (-1: the source itself)", layer);
  table.add("timestep", "the timestep of that cell", timestep);
  table.add("cosine", "cos(m_source, m_member) there", cosine);
  table.add("gamma_star", "the best scale of the source's vector for this member", gamma);
  table.add("residual", "predicted transfer residual |m_member - gamma_star m_source| / |m_member|", residual);
  table.add("residual_unit_gamma", "the residual at gamma = 1", residual_unit);
  return table;
}

std::string transfer_group_text(const std::vector<TransferGroup>& groups, const std::vector<TransferLink>& links, double alpha,
                                double max_residual) {
  std::string text;
  std::string last;
  for (const auto& g : groups) {
    const std::string here = g.model + " / " + g.perturbation;
    if (here != last)
      text += fmt::format("{}{}: vector-transfer groups (every member's mean contrast serves every other: cosine q <= {}, "
                          "residual after the best scale <= {})\n",
                          last.empty() ? "" : "\n", here, alpha, max_residual);
    last = here;
    std::vector<std::string> parts;
    for (const auto& member : g.members) {
      if (member == g.source) continue;
      if (const auto* l = find_link(links, g, member))
        parts.push_back(fmt::format("{} (layer {}, t {:g}: residual {:.2f}, gamma* {:.2f}, at gamma 1 {:.2f})", member, l->layer,
                                    l->timestep, l->residual, l->gamma, l->residual_unit));
    }
    text += fmt::format("  source {}: {}\n", g.source, parts.empty() ? std::string("alone") : fmt::format("{}", fmt::join(parts, "; ")));
  }
  return text;
}

}  // namespace wam::analysis
