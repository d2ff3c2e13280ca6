// wam-separability analyze FILE... -o DIR : separability, pairwise, groups and predict in one
// run, with a report folder (report.md and every CSV / JSON / HDF5 behind it).
#include <filesystem>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "cli/command.hpp"
#include "cli/output_option.hpp"
#include "cli/figure_renderer.hpp"
#include "cli/pairwise_output.hpp"
#include "cli/report_parts.hpp"
#include "io/atomic_output.hpp"
#include "wamsep/dump_reader.hpp"
#include "wamsep/error.hpp"
#include "io/printable_text.hpp"
#include "io/output_set.hpp"

namespace wam::cli {
namespace {

// The singleton sets of a pairwise run are exactly the separability sweep.
analysis::SweepResults singleton_results(const analysis::PairwiseRun& run, std::vector<analysis::TaskSet>& sets) {
  analysis::SweepResults results;
  for (std::size_t s = 0; s < run.sets.size(); ++s)
    if (run.sets[s].entries.size() == 1) {
      sets.push_back(run.sets[s]);
      results.results.push_back(run.results.results[s]);
    }
  return results;
}

}  // namespace

int run_analyze(const std::vector<std::string>& args) {
  MetricCliOptions metric;
  std::string output, summary_name = "best-cell", link = "significant";
  double threshold = analysis::kDefaultGroupThreshold;
  bool figures = false;
  po::options_description options("analyze options");
  metric.add_to(options);
  add_grouping_options(options, summary_name, threshold, link);
  options.add_options()("output,o", po::value(&output)->required(), "report folder (created if missing)")(
      "figures", po::bool_switch(&figures), "also render the notebooks' figures into DIR/figures (needs Python)");
  po::variables_map values;
  if (!parse_options("analyze", "FILE... -o DIR [options]", options, "files", args, values)) return kExitOk;
  const auto rule = grouping_rule(summary_name, threshold, link, metric);
  check_output_option(output, OutputKind::folder);
  metric.metric();
  const auto dumps = metric.open_dumps();
  io::refuse_output_over_input("-o", (std::filesystem::path(output) / "").string(), {"report.md", "separability.csv", "separability.json", "separability.h5", "separability_summary.csv", "pairwise.csv", "pairwise_best-layer.csv", "pairwise_mean.csv", "pairwise_best-cell.csv", "pairwise_pairs.csv", "pairwise.h5", "pairwise.json", "groups.csv", "groups.json", "predict.csv", "predict.json"}, metric.files);
  std::error_code error;
  std::filesystem::create_directories(output, error);
  if (error || !std::filesystem::is_directory(output))
    throw InputError(fmt::format("{}: cannot create the report folder: {}", output, error ? error.message() : "not a folder"));
  const std::string dir = (std::filesystem::path(output) / "").string();

  const auto sweep = run_pairwise_sweep(metric, dumps);
  const auto& groups = sweep.groups;
  const auto& run = sweep.run;
  std::vector<analysis::TaskSet> singles;
  const auto separability = singleton_results(run, singles);
  const auto summaries = analysis::summarize_sets(dumps, groups, singles, separability);
  // The folder's files are one set: all new, or all as before (README, "Outputs").
  io::OutputSet set;
  const auto separability_rows = analysis::sweep_table(dumps, groups, singles, separability, metric.alpha, analysis::TaskColumns::single);
  const auto separability_arrays = io::array_document(analysis::sweep_point_arrays(separability, metric.save_null));
  const auto separability_summary = analysis::summary_table(summaries);
  add_sweep_outputs(set, dir + "separability", separability_rows, separability_summary,
                    metric.metadata("separability", sweep.record), separability_arrays);
  const auto pairwise = pairwise_tables(dumps, groups, metric.alpha, run);
  add_pairwise_outputs(set, dir + "pairwise", pairwise, metric.metadata("pairwise", sweep.record));

  const auto summary = rule.summary;
  const auto groupings = analysis::group_matrices(dumps, groups, run.matrices, rule);
  const auto grouping_rows = grouping_table(groupings, rule);
  set.csv_and_json(dir + "groups", grouping_rows, grouping_metadata(metric.metadata("groups", sweep.record), rule));
  const auto cases = group_cases(groupings, summary);
  const auto predictions = analysis::predict_groups(cases, threshold, metric.alpha);
  const auto prediction_rows = prediction_table(predictions);
  set.csv_and_json(dir + "predict", prediction_rows, prediction_metadata(metric.metadata("predict", sweep.record), threshold, metric.alpha));

  // Paths and option values as given: shown through io::printable, one line each.
  std::string report = fmt::format("# Separability report\n\nFiles: {}\n\nOptions:\n\n",
                                   io::printable(fmt::format("{}", fmt::join(metric.files, ", "))));
  for (const auto& [key, value] : metric.metadata("analyze", sweep.record))
    report += fmt::format("- `{}` = {}\n", key, io::printable(io::value_text(value)));
  report += fmt::format("- `run_id` = {} (shared by every file of this folder)\n", set.run_id());
  report += "\n## Separability per task (paper Fig. 2)\n\nMean hinge loss over timesteps per block; 0 = separable, ~1 = not.\n\n";
  report += separability_summary_text(summaries, metric.alpha, true);
  report += "\n" + chance_explanation(metric.permutations, metric.alpha);
  report += "\n## Pairwise pooled hinge loss (paper Fig. 3)\n\n";
  for (const auto& m : run.matrices) report += matrix_text(m, summary, true) + "\n";
  report += "## Task groups\n\n" + grouping_text(groupings, rule, true);
  report += "## Steerability prediction\n\n" + prediction_text(predictions, threshold, metric.alpha, true);
  report += "\nFiles in this folder: separability.{csv,json,h5}, separability_summary.csv, pairwise.{csv,json,h5}, pairwise_best-layer.csv, "
            "pairwise_mean.csv, pairwise_best-cell.csv, pairwise_pairs.csv, groups.{csv,json}, predict.{csv,json}; each JSON holds "
            "the options and what each of its files holds (columns, their types and meaning).\n";
  set.text(dir + "report.md", report);
  set.write();
  fmt::print("{}", report);
  if (figures) fmt::print(stderr, "{}\n", render_report_figures(dir));
  return kExitOk;
}

}  // namespace wam::cli
