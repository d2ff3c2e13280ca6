#include "cli/pairwise_output.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "analysis/sweep_table.hpp"
#include "cli/text_table.hpp"
#include "io/printable_text.hpp"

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
                          const PairColumnNames& names, bool best_layer) {
  std::vector<std::string> model, perturbation, first, second;
  std::vector<double> hinge;
  std::vector<std::int64_t> layer;
  for (const auto& m : matrices)
    for (std::size_t i = 0; i < m.tasks.size(); ++i)
      for (std::size_t j = 0; j < m.tasks.size(); ++j) {
        model.push_back(m.model), perturbation.push_back(m.perturbation);
        first.push_back(m.tasks[i]), second.push_back(m.tasks[j]);
        hinge.push_back(m.summary(summary)(i, j));
        layer.push_back(m.best_layer_index(i, j));
      }
  io::ResultTable table;
  table.add("model", model);
  table.add("perturbation", perturbation);
  table.add(names.first, first);
  table.add(names.second, second);
  table.add(names.hinge, hinge);
  if (best_layer) table.add("best_layer", layer);
  return table;
}

}  // namespace

io::ResultTable pair_cases_table(const std::vector<analysis::PairwiseMatrix>& matrices, analysis::PairSummary summary) {
  return pair_rows(matrices, summary, {"source_task", "target_task", "hinge_loss"}, true);
}

PairwiseTables pairwise_tables(const io::DumpSet& dumps, const std::vector<analysis::TaskGroup>& groups,
                               const analysis::PairwiseRun& run) {
  PairwiseTables tables;
  tables.rows = analysis::sweep_table(dumps, groups, run.sets, run.results);
  const PairColumnNames names{"task_a", "task_b", "pooled_hinge_loss"};
  tables.best_layer = pair_rows(run.matrices, analysis::PairSummary::best_layer, names, false);
  tables.mean = pair_rows(run.matrices, analysis::PairSummary::mean, names, false);
  tables.pairs = pair_cases_table(run.matrices, analysis::PairSummary::best_layer);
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
  set.csv(prefix + "_pairs.csv", tables.pairs, metadata);
  set.hdf5(prefix + ".h5", tables.rows, metadata, tables.arrays);
}

std::vector<Grouping> group_all(const io::DumpSet& dumps, const std::vector<analysis::TaskGroup>& groups,
                                const std::vector<analysis::PairwiseMatrix>& matrices, analysis::PairSummary summary,
                                double threshold) {
  std::vector<Grouping> out;
  for (std::size_t g = 0; g < matrices.size(); ++g) {
    Grouping grouping{&matrices[g], analysis::group_tasks(matrices[g].summary(summary), threshold)};
    std::vector<int> planted;
    bool has_truth = true;
    for (std::size_t e : groups[g].entries) {
      const auto truth = dumps.entries()[e].truth_group;
      has_truth = has_truth && truth >= -1;
      // Tasks in no planted group are singletons: give each a label of its own.
      planted.push_back(truth >= 0 ? static_cast<int>(truth) : 1000 + static_cast<int>(planted.size()));
    }
    if (has_truth)
      grouping.planted_ari = analysis::adjusted_rand_index(
          analysis::group_labels(grouping.groups, static_cast<int>(planted.size())), planted);
    out.push_back(grouping);
  }
  return out;
}

std::string grouping_text(const std::vector<Grouping>& groupings, analysis::PairSummary summary, double threshold,
                          bool markdown) {
  std::string text;
  for (const auto& g : groupings) {
    const auto& m = *g.matrix;
    text += fmt::format("{} / {}: task groups (complete linkage, every pooled hinge loss inside a group <= {}, {} summary)\n",
                        io::printable(m.model), io::printable(m.perturbation), threshold,
                        analysis::pair_summary_name(summary));
    TextTable table({"source", "targets", "max pooled loss", "source's own loss"}, {false, false, true, true});
    for (std::size_t k = 0; k < g.groups.groups.size(); ++k) {
      std::vector<std::string> members;
      for (int t : g.groups.groups[k]) members.push_back(m.tasks[t]);
      const int source = g.groups.sources[k];
      table.add_row({m.tasks[source], fmt::format("{}", fmt::join(members, ", ")), fmt::format("{:.3f}", g.groups.max_within[k]),
                     fmt::format("{:.3f}", m.summary(summary)(source, source))});
    }
    text += table.render(markdown);
    if (g.planted_ari > -2) text += fmt::format("planted groups in the dump: adjusted Rand index {:.3f}\n", g.planted_ari);
    text += "\n";
  }
  return text;
}

io::ResultTable grouping_table(const std::vector<Grouping>& groupings, analysis::PairSummary summary) {
  std::vector<std::string> model, perturbation, source, targets;
  std::vector<std::int64_t> group_index, size;
  std::vector<double> max_within, own;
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
      own.push_back(g.matrix->summary(summary)(g.groups.sources[k], g.groups.sources[k]));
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
  return table;
}

io::Metadata grouping_metadata(io::Metadata metadata, double threshold, analysis::PairSummary summary) {
  metadata.emplace_back("threshold", io::format_number(threshold));
  metadata.emplace_back("summary", analysis::pair_summary_name(summary));
  return metadata;
}

std::vector<analysis::SteeringCase> group_cases(const std::vector<Grouping>& groupings, analysis::PairSummary summary) {
  std::vector<analysis::SteeringCase> cases;
  for (const auto& g : groupings)
    for (std::size_t k = 0; k < g.groups.groups.size(); ++k) {
      const int source = g.groups.sources[k];
      for (int target : g.groups.groups[k])
        cases.push_back({g.matrix->model, g.matrix->perturbation, g.matrix->tasks[source], g.matrix->tasks[target],
                         g.matrix->summary(summary)(source, target)});
    }
  return cases;
}

}  // namespace wam::cli
