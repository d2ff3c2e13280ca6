#include "cli/pairwise_output.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "analysis/sweep_table.hpp"
#include "cli/text_table.hpp"
#include "wamsep/error.hpp"
#include "io/printable_text.hpp"
#include <limits>

namespace wam::cli {

std::string matrix_text(const analysis::PairwiseMatrix& m, analysis::PairSummary summary, bool markdown) {
  std::vector<std::string> header{"task"};
  header.insert(header.end(), m.tasks.begin(), m.tasks.end());
  TextTable table(header, std::vector<bool>(header.size(), true));
  const auto& values = m.summary(summary);
  for (std::size_t i = 0; i < m.tasks.size(); ++i) {
    std::vector<std::string> row{m.tasks[i]};
    for (std::size_t j = 0; j < m.tasks.size(); ++j) row.push_back(fmt::format("{:.3f}", values(i, j)));
    table.add_row(row);
  }
  return fmt::format("{} / {}: pooled hinge loss, {} summary\n{}", io::printable(m.model), io::printable(m.perturbation),
                     analysis::pair_summary_name(summary), table.render(markdown));
}

namespace {

struct PairColumnNames {
  const char* first;
  const char* second;
  const char* hinge;
};

// One row per (model, perturbation, task, task) of every matrix, in matrix order; with
// best_layer, also the layer where the best-layer summary is reached.
io::ResultTable pair_rows(const std::vector<analysis::PairwiseMatrix>& matrices, analysis::PairSummary summary,
                          const PairColumnNames& names, bool cases) {
  std::vector<std::string> model, perturbation, first, second;
  std::vector<double> hinge, p, timestep;
  std::vector<std::int64_t> layer, pairs;
  const bool has_null = !matrices.empty() && matrices.front().has_null;
  for (const auto& m : matrices)
    for (std::size_t i = 0; i < m.tasks.size(); ++i)
      for (std::size_t j = 0; j < m.tasks.size(); ++j) {
        model.push_back(m.model), perturbation.push_back(m.perturbation);
        first.push_back(m.tasks[i]), second.push_back(m.tasks[j]);
        hinge.push_back(m.summary(summary)(i, j));
        p.push_back(m.summary_p(summary)(i, j));
        pairs.push_back(m.n_pairs(i, j));
        const bool cell = summary == analysis::PairSummary::best_cell;
        layer.push_back(cell ? m.best_cell_layer(i, j) : m.best_layer_index(i, j));
        timestep.push_back(m.best_cell_timestep(i, j));
      }
  io::ResultTable table;
  table.add("model", model);
  table.add("perturbation", perturbation);
  table.add(names.first, first);
  table.add(names.second, second);
  table.add(names.hinge, hinge);
  if (has_null) table.add("p_value", p);
  table.add("n_pairs", pairs);
  if (cases && summary != analysis::PairSummary::mean) table.add("best_layer", layer);
  if (cases && summary == analysis::PairSummary::best_cell) table.add("best_timestep", timestep);
  // What hinge_loss is, on every row: predict --cases groups by it.
  if (cases) table.add("summary", std::vector<std::string>(model.size(), analysis::pair_summary_name(summary)));
  return table;
}

}  // namespace

io::ResultTable pair_cases_table(const std::vector<analysis::PairwiseMatrix>& matrices, analysis::PairSummary summary) {
  return pair_rows(matrices, summary, {"source_task", "target_task", "hinge_loss"}, true);
}

PairwiseTables pairwise_tables(const io::DumpSet& dumps, const std::vector<analysis::TaskGroup>& groups, double alpha,
                               const analysis::PairwiseRun& run) {
  PairwiseTables tables;
  tables.rows = analysis::sweep_table(dumps, groups, run.sets, run.results, alpha);
  const PairColumnNames names{"task_a", "task_b", "pooled_hinge_loss"};
  tables.best_layer = pair_rows(run.matrices, analysis::PairSummary::best_layer, names, false);
  tables.mean = pair_rows(run.matrices, analysis::PairSummary::mean, names, false);
  tables.best_cell = pair_rows(run.matrices, analysis::PairSummary::best_cell, names, false);
  tables.pairs = pair_cases_table(run.matrices, analysis::PairSummary::best_cell);
  auto& arrays = tables.arrays;
  for (const auto& m : run.matrices) {
    const std::string base = "pairwise/" + m.model + "/" + m.perturbation + "/";
    const auto K = static_cast<std::uint64_t>(m.tasks.size());
    arrays.push_back({base + "hinge", {K, K, m.layers.size(), m.timesteps.size()}, m.hinge});
    std::vector<double> best(m.best_layer.data(), m.best_layer.data() + K * K), mean(m.mean.data(), m.mean.data() + K * K);
    std::vector<std::int64_t> best_index(m.best_layer_index.data(), m.best_layer_index.data() + K * K);
    arrays.push_back({base + "best_layer_hinge", {K, K}, best});  // symmetric: storage order does not matter
    arrays.push_back({base + "best_layer_index", {K, K}, best_index});
    arrays.push_back({base + "mean_hinge", {K, K}, mean});
    arrays.push_back({base + "best_cell_hinge", {K, K}, std::vector<double>(m.best_cell.data(), m.best_cell.data() + K * K)});
    if (m.has_null)
      for (const auto which : {analysis::PairSummary::best_cell, analysis::PairSummary::best_layer, analysis::PairSummary::mean}) {
        const auto& p = m.summary_p(which);
        // Not symmetric in storage terms only if p were: it is (one pooled set per pair).
        arrays.push_back({base + analysis::pair_summary_name(which) + "_p", {K, K}, std::vector<double>(p.data(), p.data() + K * K)});
      }
    arrays.push_back({base + "layers", {m.layers.size()}, std::vector<std::int64_t>(m.layers.begin(), m.layers.end())});
    arrays.push_back({base + "timesteps", {m.timesteps.size()}, m.timesteps});
  }
  return tables;
}

void add_pairwise_outputs(io::OutputSet& set, const std::string& prefix, const PairwiseTables& tables,
                          const io::Metadata& metadata) {
  set.csv(prefix + ".csv", tables.rows, metadata);
  set.csv(fmt::format("{}_{}.csv", prefix, analysis::pair_summary_name(analysis::PairSummary::best_layer)), tables.best_layer, metadata);
  set.csv(fmt::format("{}_{}.csv", prefix, analysis::pair_summary_name(analysis::PairSummary::mean)), tables.mean, metadata);
  set.csv(fmt::format("{}_{}.csv", prefix, analysis::pair_summary_name(analysis::PairSummary::best_cell)), tables.best_cell, metadata);
  set.csv(prefix + "_pairs.csv", tables.pairs, metadata);
  set.hdf5(prefix + ".h5", tables.rows, metadata, tables.arrays);
}

namespace {

// The largest q-value of the links inside a group (a singleton: its own).
double max_q_within(const Grouping& g, std::size_t k) {
  double worst = 0;
  for (int a : g.groups.groups[k])
    for (int b : g.groups.groups[k]) worst = std::max(worst, g.q(a, b));
  return worst;
}

std::string rule_text(const GroupingRule& rule) {
  return rule.link == analysis::LinkRule::significant
             ? fmt::format("complete linkage, every pooled hinge loss inside a group <= {} and below its own chance level "
                           "(Benjamini-Hochberg q <= {}), {} summary",
                           rule.threshold, rule.alpha, analysis::pair_summary_name(rule.summary))
             : fmt::format("complete linkage, every pooled hinge loss inside a group <= {}, {} summary", rule.threshold,
                           analysis::pair_summary_name(rule.summary));
}

}  // namespace

std::string grouping_text(const std::vector<Grouping>& groupings, const GroupingRule& rule, bool markdown) {
  std::string text;
  for (const auto& g : groupings) {
    const auto& m = *g.matrix;
    text += fmt::format("{} / {}: task groups ({})\n", io::printable(m.model), io::printable(m.perturbation), rule_text(rule));
    const bool q = m.has_null;
    std::vector<std::string> header{"source", "targets", "max pooled loss", "source's own loss"};
    if (q) header.push_back("max q");
    TextTable table(header, {false, false, true, true, true});
    for (std::size_t k = 0; k < g.groups.groups.size(); ++k) {
      std::vector<std::string> members;
      for (int t : g.groups.groups[k]) members.push_back(m.tasks[t]);
      const int source = g.groups.sources[k];
      std::vector<std::string> row{m.tasks[source], fmt::format("{}", fmt::join(members, ", ")),
                                   fmt::format("{:.3f}", g.groups.max_within[k]),
                                   fmt::format("{:.3f}", m.summary(rule.summary)(source, source))};
      if (q) row.push_back(fmt::format("{:.3g}", max_q_within(g, k)));
      table.add_row(row);
    }
    text += table.render(markdown);
    if (g.planted_ari) text += fmt::format("planted groups in the dump: adjusted Rand index {:.3f}\n", *g.planted_ari);
    text += "\n";
  }
  return text;
}

io::ResultTable grouping_table(const std::vector<Grouping>& groupings, const GroupingRule& rule) {
  std::vector<std::string> model, perturbation, source, targets;
  std::vector<std::int64_t> group_index, size;
  std::vector<double> max_within, own, max_q;
  for (const auto& g : groupings)
    for (std::size_t k = 0; k < g.groups.groups.size(); ++k) {
      std::vector<std::string> members;
      for (int t : g.groups.groups[k]) members.push_back(g.matrix->tasks[t]);
      model.push_back(g.matrix->model), perturbation.push_back(g.matrix->perturbation);
      group_index.push_back(static_cast<std::int64_t>(k));
      source.push_back(g.matrix->tasks[g.groups.sources[k]]);
      targets.push_back(fmt::format("{}", fmt::join(members, " ")));
      size.push_back(static_cast<std::int64_t>(members.size()));
      max_within.push_back(g.groups.max_within[k]);
      own.push_back(g.matrix->summary(rule.summary)(g.groups.sources[k], g.groups.sources[k]));
      max_q.push_back(max_q_within(g, k));
    }
  io::ResultTable table;
  table.add("model", model);
  table.add("perturbation", perturbation);
  table.add("group", group_index);
  table.add("source_task", source);
  table.add("tasks", targets);
  table.add("size", size);
  table.add("max_pooled_hinge_loss", max_within);
  table.add("source_own_hinge_loss", own);
  if (!groupings.empty() && groupings.front().matrix->has_null) table.add("max_q_value", max_q);
  return table;
}

io::Metadata grouping_metadata(io::Metadata metadata, const GroupingRule& rule) {
  metadata.emplace_back("threshold", io::format_number(rule.threshold));
  metadata.emplace_back("summary", analysis::pair_summary_name(rule.summary));
  metadata.emplace_back("rule", analysis::link_rule_name(rule.link));
  metadata.emplace_back("grouping", rule_text(rule));
  return metadata;
}

void add_grouping_options(po::options_description& options, std::string& summary, double& threshold, std::string& link) {
  options.add_options()("summary", po::value(&summary)->default_value(summary),
                        "pair summary: best-cell (min over layer x timestep), best-layer or mean")(
      "threshold", number_value(&threshold),
      "largest pooled hinge loss allowed inside a group and predicted steerable (README, 'Task groups')")(
      "rule", po::value(&link)->default_value(link),
      "significant: a pair links when its loss is <= threshold and beats its own chance level (q <= --alpha); "
      "threshold: the loss alone");
}

GroupingRule grouping_rule(const std::string& summary, double threshold, const std::string& link, const MetricCliOptions& metric) {
  if (!(threshold >= 0) || threshold > 10) throw UsageError(fmt::format("--threshold: expected a number in [0, 10], got {}", threshold));
  const GroupingRule rule{analysis::parse_pair_summary(summary), threshold, analysis::parse_link_rule(link), metric.alpha};
  if (rule.link == analysis::LinkRule::significant && metric.permutations == 0)
    throw UsageError("--rule significant needs the chance level: --permutations must be > 0 (or use --rule threshold)");
  return rule;
}

std::vector<analysis::SteeringCase> matrix_cases(const std::vector<analysis::PairwiseMatrix>& matrices, analysis::PairSummary summary) {
  std::vector<analysis::SteeringCase> cases;
  for (const auto& m : matrices)
    for (std::size_t i = 0; i < m.tasks.size(); ++i)
      for (std::size_t j = 0; j < m.tasks.size(); ++j)
        cases.push_back({m.model, m.perturbation, m.tasks[i], m.tasks[j], m.summary(summary)(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j))});
  return cases;
}

std::vector<analysis::SteeringCase> group_cases(const std::vector<Grouping>& groupings, analysis::PairSummary summary) {
  std::vector<analysis::SteeringCase> cases;
  for (const auto& g : groupings)
    for (std::size_t k = 0; k < g.groups.groups.size(); ++k) {
      const int source = g.groups.sources[k];
      for (int target : g.groups.groups[k]) {
        const auto& m = *g.matrix;
        cases.push_back({m.model, m.perturbation, m.tasks[source], m.tasks[target], m.summary(summary)(source, target),
                         m.has_null ? m.summary_p(summary)(source, target) : std::numeric_limits<double>::quiet_NaN(),
                         m.n_pairs(source, target)});
      }
    }
  return cases;
}

}  // namespace wam::cli
