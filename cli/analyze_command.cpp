// wam-separability analyze FILE... -o DIR : separability, pairwise, groups and predict in one
// run, with a report folder (report.md and every CSV / JSON / HDF5 behind it, and with --figures
// the figures of the notebooks, drawn by notebooks/report_figures.py).
#include <filesystem>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <optional>

#include "analysis/sweep_warnings.hpp"
#include "cli/calibration.hpp"
#include "cli/command.hpp"
#include "cli/rank_output.hpp"
#include "cli/output_option.hpp"
#include "cli/figure_renderer.hpp"
#include "cli/pairwise_output.hpp"
#include "cli/report_markdown.hpp"
#include "cli/verdict_output.hpp"
#include "cli/report_parts.hpp"
#include "io/atomic_output.hpp"
#include "io/input_file.hpp"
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

// The figure script's log in the report folder (DIR/figures.log), the one file a failed rendering writes there.
std::string keep_failure_log(const std::string& dir, const FigureFailure& failure) {
  const auto path = std::filesystem::path(dir) / "figures.log";
  io::AtomicOutput log(path.string());
  io::write_temporary(log, failure.log);
  log.commit();
  return path.string();
}

}  // namespace

int run_analyze(const std::vector<std::string>& args) {
  MetricCliOptions metric;
  std::string output, outcomes_path, summary_name = "best-cell", link = "significant";
  double threshold = analysis::kDefaultGroupThreshold;
  bool figures = false;
  po::options_description options("analyze options");
  VerdictCli verdict;
  metric.add_to(options);
  add_grouping_options(options, summary_name, threshold, link);
  verdict.add_to(options);
  options.add_options()("output,o", po::value(&output)->required(), "report folder (created if missing)")(
      "outcomes", po::value(&outcomes_path),
      "CSV of measured steering outcomes (model, perturbation, source_task, target_task, success_unsteered, "
      "success_steered[, n_trials]): their agreement with the hinge losses (paper Fig. 7) in the report, "
      "predict_calibration.csv, predict_outcomes.csv and predict.json")(
      "figures", po::bool_switch(&figures),
      "also draw the notebooks' figures into DIR/figures and embed them in report.md (needs Python with matplotlib "
      "and h5py; if it is missing or a figure fails: exit 4, nothing written)");
  po::variables_map values;
  if (!parse_options("analyze", "FILE... -o DIR [options]", options, "files", args, values)) return kExitOk;
  const auto rule = grouping_rule(summary_name, threshold, link, metric);
  verdict.prepare();
  verdict.options.alpha = metric.alpha;
  check_output_option(output, OutputKind::folder);
  // Before any work: a run asked for figures that cannot have them stops here.
  if (figures)
    if (const auto problem = figure_stack_problem()) throw FigureError(*problem);
  if (!outcomes_path.empty())
    if (auto refusal = io::refuse_input_file(outcomes_path, "a CSV file")) throw InputError(*refusal);
  const auto metric_options = metric.metric();
  const auto dumps = metric.open_dumps();
  auto inputs = metric.files;
  if (!outcomes_path.empty()) inputs.push_back(outcomes_path);
  io::refuse_output_over_input("-o", (std::filesystem::path(output) / "").string(), {"report.md", "separability.csv", "separability.json", "separability.h5", "separability_summary.csv", "pairwise.csv", "pairwise_best-layer.csv", "pairwise_mean.csv", "pairwise_best-cell.csv", "pairwise_pairs.csv", "pairwise_transfer.csv", "pairwise_transfer-groups.csv", "pairwise.h5", "pairwise.json", "groups.csv", "groups.json", "predict.csv", "predict.json", "predict_calibration.csv", "predict_outcomes.csv", "predict_predictors.csv", "predict_verdicts.csv"}, inputs);
  std::error_code error;
  std::filesystem::create_directories(output, error);
  if (error || !std::filesystem::is_directory(output))
    throw InputError(fmt::format("{}: cannot create the report folder: {}", output, error ? error.message() : "not a folder"));
  const std::string dir = (std::filesystem::path(output) / "").string();

  const auto sweep = run_pairwise_sweep(metric, metric_options, dumps);
  const auto& groups = sweep.groups;
  const auto& run = sweep.run;
  std::vector<analysis::TaskSet> singles;
  const auto separability = singleton_results(run, singles);
  const auto summaries = analysis::summarize_sets(dumps, groups, singles, separability);
  const auto separability_rows = analysis::sweep_table(dumps, groups, singles, separability, metric.alpha, analysis::TaskColumns::single);
  const auto separability_arrays = io::array_document(analysis::sweep_point_arrays(separability, metric.save_null));
  const auto separability_summary = analysis::summary_table(summaries);
  // The separability files carry the warnings of their own rows (the singleton sets), as a
  // separate `separability` run does: counts of rows (rank, flat spectra) differ from pairwise's.
  RunRecord separability_record = sweep.record;
  separability_record.warnings = analysis::sweep_warnings(dumps, groups, singles, separability, metric.components);
  const auto pairwise = pairwise_tables(dumps, groups, metric.alpha, run);
  const auto groupings = analysis::group_matrices(dumps, groups, run.matrices, rule);
  const auto grouping_rows = grouping_table(groupings, rule);
  const auto cases = group_cases(groupings, rule.summary);
  const auto predictions = analysis::predict_groups(cases, threshold, metric.alpha);
  const auto prediction_rows = prediction_table(predictions);
  const auto steering = steering_verdicts(dumps, groups, run, predictions, verdict, true);
  const auto all_pairs = matrix_cases(run.matrices, rule.summary);
  const auto calibration = outcomes_path.empty() ? std::optional<Calibration>{}
                                                 : calibrate(all_pairs, outcomes_path, metric.alpha,
                                                             outcome_predictors(all_pairs, threshold, &steering), verdict.gain_threshold);
  // The folder's files are one set: all new, or all as before (README, "Outputs").
  const auto add_tables = [&](io::OutputSet& set, const std::string& prefix) {
    add_sweep_outputs(set, prefix + "separability", separability_rows, separability_summary,
                      metric.metadata("separability", separability_record), separability_arrays);
    add_pairwise_outputs(set, prefix + "pairwise", pairwise, metric.metadata("pairwise", sweep.record));
    set.csv_and_json(prefix + "groups", grouping_rows, grouping_metadata(metric.metadata("groups", sweep.record), rule));
    add_prediction_outputs(set, prefix + "predict", prediction_rows,
                           verdict.with_options(prediction_metadata(metric.metadata("predict", sweep.record), threshold, metric.alpha)),
                           calibration ? &*calibration : nullptr, &steering.table);
  };

  if (!this_rank_writes()) return kExitOk;  // rank 0 of an MPI job writes and prints

  // The figures are drawn from a copy of the tables in a staging folder; only when every figure
  // rendered do they join the folder's set.
  std::vector<RenderedFile> rendered;
  if (figures) {
    FigureStaging staging;
    io::OutputSet staged;
    add_tables(staged, staging.data_dir());
    staged.write();
    auto drawn = render_report_figures(staging);
    if (drawn.failure)
      throw FigureError(fmt::format("--figures: drawing the figures failed ({}); its log: {}; nothing else was written",
                                    io::printable(drawn.failure->last_line), keep_failure_log(dir, *drawn.failure)));
    rendered = std::move(drawn.files);
  }

  io::OutputSet set;
  add_tables(set, dir);
  std::vector<std::string> figure_names;
  for (const auto& file : rendered) {
    std::filesystem::create_directories(std::filesystem::path(dir) / std::filesystem::path(file.name).parent_path());
    set.text(dir + file.name, file.bytes);
    if (file.name.starts_with("figures/")) figure_names.push_back(file.name);
  }
  const std::string report = report_markdown({dumps, metric.files, summaries, run.matrices, groupings, rule, predictions,
                                              threshold, metric.permutations, calibration ? &*calibration : nullptr,
                                              figure_names, metric.metadata("analyze", sweep.record), set.run_id(),
                                              steering.text});
  set.text(dir + "report.md", report);
  set.write();
  fmt::print("{}", report);
  if (figures) fmt::print(stderr, "figures: rendered {} files into {}figures\n", figure_names.size(), dir);
  return kExitOk;
}

}  // namespace wam::cli
