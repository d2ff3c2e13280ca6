// wam-separability analyze FILE... -o DIR : separability, pairwise, groups and predict in one
// run, with a report folder (report.md and every CSV / JSON / HDF5 behind it).
#include <filesystem>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "cli/command.hpp"
#include "cli/pairwise_output.hpp"
#include "cli/report_parts.hpp"
#include "io/atomic_output.hpp"
#include "io/dump_reader.hpp"
#include "io/error.hpp"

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
  std::string output;
  double threshold = analysis::kDefaultGroupThreshold;
  po::options_description options("analyze options");
  metric.add_to(options);
  options.add_options()("output,o", po::value(&output)->required(), "report folder (created if missing)")(
      "threshold", po::value(&threshold)->default_value(threshold), "task-group and steerability threshold on the pooled hinge loss");
  po::variables_map values;
  if (!parse_options("analyze", "FILE... -o DIR [options]", options, "files", args, values)) return kExitOk;
  if (!(threshold >= 0) || threshold > 10) throw UsageError(fmt::format("--threshold: expected a number in [0, 10], got {}", threshold));
  metric.metric();
  const auto dumps = io::DumpSet::open(metric.files);
  std::error_code error;
  std::filesystem::create_directories(output, error);
  if (error || !std::filesystem::is_directory(output))
    throw InputError(fmt::format("{}: cannot create the report folder: {}", output, error ? error.message() : "not a folder"));
  const std::string dir = (std::filesystem::path(output) / "").string();

  std::vector<analysis::TaskGroup> groups;
  const auto run = run_pairwise_sweep(metric, dumps, groups);
  std::vector<analysis::TaskSet> singles;
  const auto separability = singleton_results(run, singles);
  const auto summaries = analysis::summarize_sets(dumps, groups, singles, separability);
  write_sweep_outputs(dir + "separability", analysis::sweep_table(dumps, groups, singles, separability),
                      metric.metadata("separability"), analysis::sweep_point_arrays(separability));
  write_pairwise_outputs(dir + "pairwise", dumps, groups, run, metric.metadata("pairwise"));

  const auto summary = analysis::PairSummary::best_layer;
  const auto groupings = group_all(dumps, groups, run.matrices, summary, threshold);
  auto group_metadata = metric.metadata("groups");
  group_metadata.emplace_back("threshold", io::format_number(threshold));
  group_metadata.emplace_back("summary", analysis::pair_summary_name(summary));
  const auto grouping = grouping_table(groupings, summary);
  io::write_csv(dir + "groups.csv", grouping, group_metadata);
  io::write_json(dir + "groups.json", grouping, group_metadata);

  std::vector<analysis::SteeringCase> cases;
  for (const auto& g : groupings)
    for (std::size_t k = 0; k < g.groups.groups.size(); ++k)
      for (int target : g.groups.groups[k])
        cases.push_back({g.matrix->model, g.matrix->perturbation, g.matrix->tasks[g.groups.sources[k]], g.matrix->tasks[target],
                         g.matrix->best_layer(g.groups.sources[k], target)});
  const auto predictions = analysis::predict_groups(cases, threshold);
  auto predict_metadata = metric.metadata("predict");
  predict_metadata.emplace_back("threshold", io::format_number(threshold));
  io::write_csv(dir + "predict.csv", prediction_table(predictions), predict_metadata);
  io::write_json(dir + "predict.json", prediction_table(predictions), predict_metadata);

  std::string report = fmt::format("# Separability report\n\nFiles: {}\n\nOptions:\n\n", fmt::join(metric.files, ", "));
  for (const auto& [key, value] : metric.metadata("analyze")) report += fmt::format("- `{}` = {}\n", key, value);
  report += "\n## Separability per task (paper Fig. 2)\n\nMean hinge loss over timesteps per block; 0 = separable, ~1 = not.\n\n";
  report += separability_summary_text(summaries, true);
  report += "\n## Pairwise pooled hinge loss (paper Fig. 3)\n\n";
  for (const auto& m : run.matrices) report += matrix_text(m, summary, true) + "\n";
  report += "## Task groups\n\n" + grouping_text(groupings, summary, threshold, true);
  report += "## Steerability prediction\n\n" + prediction_text(predictions, threshold, true);
  report += "\nFiles in this folder: separability.{csv,json,h5}, pairwise.{csv,h5}, pairwise_best-layer.csv, "
            "pairwise_mean.csv, pairwise_pairs.csv, groups.{csv,json}, predict.{csv,json}.\n";
  io::write_text_file(dir + "report.md", report);
  fmt::print("{}", report);
  return kExitOk;
}

}  // namespace wam::cli
