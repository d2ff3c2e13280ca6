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
#include "cli/rank_output.hpp"
#include "cli/report_parts.hpp"
#include "cli/text_table.hpp"
#include "io/output_set.hpp"
#include "io/result_table.hpp"

namespace wam::cli {

int run_separability(const std::vector<std::string>& args) {
  MetricCliOptions metric;
  std::string output;
  bool markdown = false;
  po::options_description options("separability options");
  metric.add_to(options);
  options.add_options()("output,o", po::value(&output), "write OUT.csv and OUT.h5 (every row), OUT_summary.csv (per task) and OUT.json (the options, every row and what each file holds)")(
      "markdown", po::bool_switch(&markdown), "print the summary as a Markdown table");
  po::variables_map values;
  if (!parse_options("separability", "FILE... [options]", options, "files", args, values)) return kExitOk;
  const auto metric_options = metric.metric();
  const std::vector<std::string> suffixes = {".csv", ".json", ".h5", "_summary.csv"};
  output = output_prefix(output, suffixes);
  if (values.count("output")) check_output_option(output, OutputKind::prefix, suffixes);
  io::refuse_output_over_input("-o", output, suffixes, metric.files);
  const auto dumps = metric.open_dumps();
  const auto selected = metric.task_groups(dumps);
  const auto& groups = selected.groups;
  const auto sets = analysis::single_task_sets(groups);
  Progress progress("separability", "cells");
  const auto results = analysis::run_metric_sweep(
      dumps, groups, sets, metric_options, run_context(metric.threads, [&](std::int64_t done, std::int64_t total) { progress.update(done, total); }));
  progress.finish();
  const auto summaries = analysis::summarize_sets(dumps, groups, sets, results);
  const RunRecord record{selected.dropped_samples, metric.note_warnings(dumps, groups, sets, results), selected.axes};
  if (!this_rank_writes()) return kExitOk;  // rank 0 of an MPI job writes and prints
  if (!output.empty()) {
    const auto rows = analysis::sweep_table(dumps, groups, sets, results, metric.alpha, analysis::TaskColumns::single);
    const auto arrays = io::array_document(analysis::sweep_point_arrays(results, metric.save_null));
    const auto summary = analysis::summary_table(summaries);
    io::OutputSet set;
    add_sweep_outputs(set, output, rows, summary, metric.metadata("separability", record), arrays);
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
