// wam-separability separability FILE... : the hinge-loss metric per task x layer x timestep.
#include <algorithm>
#include <exception>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "analysis/sweep_table.hpp"
#include "cli/command.hpp"
#include "cli/output_option.hpp"
#include "io/atomic_output.hpp"
#include "cli/metric_options.hpp"
#include "cli/progress.hpp"
#include "cli/report_parts.hpp"
#include "cli/text_table.hpp"
#include "io/output_set.hpp"
#include "io/result_table.hpp"

namespace wam::cli {

std::string hinge_text(double value) { return fmt::format("{:.3f}", value); }

std::string separability_summary_text(const std::vector<analysis::SetSummary>& summaries, double alpha, bool markdown) {
  const bool chance = !summaries.empty() && summaries.front().has_null;
  std::vector<std::string> header{"model", "perturbation", "task", "first block", "best block", "final block", "best (layer, t)"};
  std::vector<bool> right{false, false, false, true, true, true, true};
  if (chance) {
    header.insert(header.end(), {"chance", "chance (best of cells)", "p best (FWE)", "verdict"});
    right.insert(right.end(), {true, true, true, false});
  }
  header.push_back("converged");
  right.push_back(true);
  TextTable table(header, right);
  for (const auto& s : summaries) {
    std::vector<std::string> row{s.model, s.perturbation, s.task, fmt::format("{} @ L{}", hinge_text(s.first), s.first_layer),
                                 fmt::format("{} @ L{}", hinge_text(s.best_block), s.best_block_layer),
                                 fmt::format("{} @ L{}", hinge_text(s.final), s.final_layer),
                                 fmt::format("{} @ ({}, {})", hinge_text(s.best), s.best_layer, s.best_timestep)};
    if (chance)
      row.insert(row.end(), {hinge_text(s.chance_cell), hinge_text(s.chance_best), fmt::format("{:.3g}", s.best_p_fwe),
                             s.best_p_fwe <= alpha ? "beats chance" : "chance level"});
    row.push_back(fmt::format("{}/{}", s.converged, s.rows));
    table.add_row(row);
  }
  return table.render(markdown);
}

std::string chance_explanation(int permutations, double alpha) {
  if (permutations == 0)
    return "no chance level (--permutations 0): a low loss at small N may be noise; see README.md, \"Chance level\".\n";
  return fmt::format(
      "chance: median loss of the same metric (PCA, projection, scaling, SVM) on {} relabelled copies of each row "
      "(pos and neg swapped inside random pairs; labels permuted where samples are unpaired: column 'null'), i.e. what a "
      "perturbation-free dump reaches here; chance (best of "
      "cells): the same for the best of all (layer, t) cells, the pick the best column makes. p best (FWE): the best "
      "cell's family-wise p-value, (1 + #{{relabellings whose best cell is as low}}) / ({} + 1); 'chance level' where it "
      "exceeds {}. A loss of 0.000 at N = 5 pairs means nothing by itself: 10 points in the 3-D space fitted to them "
      "are separable by chance; only the p-value says whether it beats that.\n",
      permutations, permutations, alpha);
}

void add_sweep_outputs(io::OutputSet& set, const std::string& prefix, const io::ResultTable& rows,
                       const io::ResultTable& summary, const io::Metadata& metadata, const std::vector<io::Array>& arrays) {
  io::require_finite(rows);  // a non-finite number stops the set before any file is written
  io::require_finite(summary);
  set.csv(prefix + ".csv", rows, metadata);
  set.json(prefix + ".json", rows, metadata);
  set.hdf5(prefix + ".h5", rows, metadata, arrays);
  set.csv(prefix + "_summary.csv", summary, metadata);
}

int run_separability(const std::vector<std::string>& args) {
  MetricCliOptions metric;
  std::string output;
  bool markdown = false;
  po::options_description options("separability options");
  metric.add_to(options);
  options.add_options()("output,o", po::value(&output), "write OUT.csv, OUT.json and OUT.h5 (every row, and the options) and OUT_summary.csv (per task)")(
      "markdown", po::bool_switch(&markdown), "print the summary as a Markdown table");
  po::variables_map values;
  if (!parse_options("separability", "FILE... [options]", options, "files", args, values)) return kExitOk;
  const auto metric_options = metric.metric();
  if (values.count("output")) check_output_option(output, OutputKind::prefix, {".csv", ".json", ".h5", "_summary.csv"});
  io::refuse_output_over_input("-o", output, {".csv", ".json", ".h5", "_summary.csv"}, metric.files);
  const auto dumps = metric.open_dumps();
  const auto groups = metric.task_groups(dumps);
  std::vector<analysis::TaskSet> sets;
  for (std::size_t g = 0; g < groups.size(); ++g)
    for (std::size_t e : groups[g].entries) sets.push_back({g, {e}});
  Progress progress("separability");
  const auto results = analysis::run_metric_sweep(dumps, groups, sets, metric_options, metric.threads,
                                                  [&](std::int64_t done, std::int64_t total) { progress.update(done, total); });
  progress.finish();
  const auto summaries = analysis::summarize_sets(dumps, groups, sets, results);
  metric.note_warnings(dumps, groups, sets, results);
  if (!output.empty()) {
    const auto rows = analysis::sweep_table(dumps, groups, sets, results, metric.alpha);
    const auto arrays = analysis::sweep_point_arrays(results, metric.save_null);
    const auto summary = analysis::summary_table(summaries);
    io::OutputSet set;
    add_sweep_outputs(set, output, rows, summary, metric.metadata("separability"), arrays);
    set.write();
  }
  fmt::print("{}", separability_summary_text(summaries, metric.alpha, markdown));
  std::int64_t narrowest = metric.components;
  for (const auto& file : dumps.files()) narrowest = std::min(narrowest, file.dim);
  const std::string fewer =
      narrowest < metric.components ? fmt::format(" ({} where D = {} < k; column 'components')", narrowest, narrowest) : "";
  fmt::print("\nhinge loss: mean over timesteps per block; 0 = separable, ~1 = not. C = {}, PCA {}, scale {}, k = {}{}.\n",
             metric.C, metric.center ? "centred" : "uncentred (mean difference kept)", metric.scale, metric.components, fewer);
  fmt::print("{}", chance_explanation(metric.permutations, metric.alpha));
  return kExitOk;
}

}  // namespace wam::cli
