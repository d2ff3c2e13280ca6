#include "cli/pairwise_output.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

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

void add_pairwise_outputs(io::OutputSet& set, const std::string& prefix, const PairwiseTables& tables,
                          const io::Metadata& metadata) {
  const auto summary_csv = [&](analysis::PairSummary which) { return fmt::format("{}_{}.csv", prefix, analysis::pair_summary_name(which)); };
  std::vector<std::string> csvs{prefix + ".csv", summary_csv(analysis::PairSummary::best_layer), summary_csv(analysis::PairSummary::mean),
                                      summary_csv(analysis::PairSummary::best_cell), prefix + "_pairs.csv"};
  set.csv(csvs[0], tables.rows);
  set.csv(csvs[1], tables.best_layer);
  set.csv(csvs[2], tables.mean);
  set.csv(csvs[3], tables.best_cell);
  set.csv(csvs[4], tables.pairs);
  // The transfer tables exist where some pair was pooled (two tasks or more).
  if (tables.transfer.rows() > 0) {
    csvs.push_back(prefix + "_transfer.csv");
    csvs.push_back(prefix + "_transfer-groups.csv");
    set.csv(csvs[5], tables.transfer);
    set.csv(csvs[6], tables.transfer_groups);
  }
  set.hdf5(prefix + ".h5", tables.rows, metadata, &tables.matrices);
  auto described = csvs;
  described.push_back(prefix + ".h5");
  set.json(prefix + ".json", nullptr, metadata, described);  // the options and the files; the rows are in OUT.csv and OUT.h5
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
  std::vector<std::string> model, perturbation, task, source;
  std::vector<std::int64_t> group_index, size;
  std::vector<double> max_within, own, max_q;
  for (const auto& g : groupings)
    for (std::size_t k = 0; k < g.groups.groups.size(); ++k) {
      const int s = g.groups.sources[k];
      for (int t : g.groups.groups[k]) {  // one row per member
        model.push_back(g.matrix->model), perturbation.push_back(g.matrix->perturbation);
        group_index.push_back(static_cast<std::int64_t>(k));
        task.push_back(g.matrix->tasks[t]);
        source.push_back(g.matrix->tasks[s]);
        size.push_back(static_cast<std::int64_t>(g.groups.groups[k].size()));
        max_within.push_back(g.groups.max_within[k]);
        own.push_back(g.matrix->summary(rule.summary)(s, s));
        max_q.push_back(max_q_within(g, k));
      }
    }
  io::ResultTable table;
  table.add("model", "the model", model);
  table.add("perturbation", "the perturbation", perturbation);
  table.add("group", "the group's number within its model and perturbation (one row per member task)", group_index);
  table.add("task", "a member task of the group", task);
  table.add("source_task", "the group's source: the member whose own directions would steer the group", source);
  table.add("size", "member tasks of the group", size);
  table.add("max_pooled_hinge_loss", "the largest pooled hinge loss between two members of the group", max_within);
  table.add("source_own_hinge_loss", "the source task's own hinge loss (the matrix diagonal)", own);
  if (!groupings.empty() && groupings.front().matrix->has_null)
    table.add("max_q_value", "the largest Benjamini-Hochberg q-value of the links inside the group", max_q);
  return table;
}

io::Metadata grouping_metadata(io::Metadata metadata, const GroupingRule& rule) {
  metadata.emplace_back("threshold", rule.threshold);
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
