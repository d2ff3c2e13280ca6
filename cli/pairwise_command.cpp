// wam-separability pairwise FILE... : every pair of tasks pooled, per layer and timestep.
#include <fmt/format.h>

#include "wamsep/pairwise.hpp"
#include "cli/command.hpp"
#include "cli/output_option.hpp"
#include "io/atomic_output.hpp"
#include "cli/metric_options.hpp"
#include "cli/pairwise_output.hpp"
#include "cli/progress.hpp"
#include "cli/rank_output.hpp"
#include "cli/report_parts.hpp"

namespace wam::cli {

int run_pairwise_command(const std::vector<std::string>& args) {
  MetricCliOptions metric;
  std::string output, summary = "best-cell";
  bool markdown = false;
  po::options_description options("pairwise options");
  metric.add_to(options);
  options.add_options()("summary", po::value(&summary)->default_value(summary),
                        "matrix printed: best-cell (min over layer x timestep), best-layer (min over layers of the mean "
                        "over timesteps) or mean (over all)")(
      "output,o", po::value(&output), "write OUT.csv, OUT_best-layer.csv, OUT_mean.csv, OUT_best-cell.csv, OUT_pairs.csv, OUT.h5 and OUT.json (the options and what each file holds); "
      "with two tasks or more also OUT_transfer.csv and OUT_transfer-groups.csv (how one task's mean contrast serves another)")(
      "markdown", po::bool_switch(&markdown), "print Markdown tables");
  po::variables_map values;
  if (!parse_options("pairwise", "FILE... [options]", options, "files", args, values)) return kExitOk;
  const auto which = analysis::parse_pair_summary(summary);
  const std::vector<std::string> suffixes = {".csv", "_best-layer.csv", "_mean.csv", "_best-cell.csv", "_pairs.csv", ".h5", ".json",
                                             "_transfer.csv", "_transfer-groups.csv"};
  output = output_prefix(output, suffixes);
  if (values.count("output")) check_output_option(output, OutputKind::prefix, suffixes);
  io::refuse_output_over_input("-o", output, suffixes, metric.files);
  const auto metric_options = metric.metric();
  const auto dumps = metric.open_dumps();
  const auto sweep = run_pairwise_sweep(metric, metric_options, dumps);
  const auto& run = sweep.run;
  if (!this_rank_writes()) return kExitOk;  // rank 0 of an MPI job writes and prints
  if (!output.empty()) {
    const auto tables = pairwise_tables(dumps, sweep.groups, metric.alpha, run);
    io::OutputSet set;
    add_pairwise_outputs(set, output, tables, metric.metadata("pairwise", sweep.record));
    set.write();
  }
  for (const auto& m : run.matrices) fmt::print("{}\n", matrix_text(m, which, markdown));
  return kExitOk;
}

int run_groups(const std::vector<std::string>& args) {
  MetricCliOptions metric;
  std::string output, summary = "best-cell", link = "significant";
  double threshold = analysis::kDefaultGroupThreshold;
  bool markdown = false;
  po::options_description options("groups options");
  metric.add_to(options);
  add_grouping_options(options, summary, threshold, link);
  options.add_options()("output,o", po::value(&output), "write OUT.csv and OUT.json (the grouping table and the options)")(
      "markdown", po::bool_switch(&markdown), "print Markdown tables");
  po::variables_map values;
  if (!parse_options("groups", "FILE... [options]", options, "files", args, values)) return kExitOk;
  const auto rule = grouping_rule(summary, threshold, link, metric);
  const std::vector<std::string> suffixes = {".csv", ".json"};
  output = output_prefix(output, suffixes);
  if (values.count("output")) check_output_option(output, OutputKind::prefix, suffixes);
  io::refuse_output_over_input("-o", output, suffixes, metric.files);
  const auto metric_options = metric.metric();
  const auto dumps = metric.open_dumps();
  const auto sweep = run_pairwise_sweep(metric, metric_options, dumps);
  const auto groupings = analysis::group_matrices(dumps, sweep.groups, sweep.run.matrices, rule);
  if (!this_rank_writes()) return kExitOk;  // rank 0 of an MPI job writes and prints
  if (!output.empty()) {
    const auto table = grouping_table(groupings, rule);
    io::OutputSet set;
    set.csv_and_json(output, table, grouping_metadata(metric.metadata("groups", sweep.record), rule));
    set.write();
  }
  fmt::print("{}", grouping_text(groupings, rule, markdown));
  return kExitOk;
}

}  // namespace wam::cli
