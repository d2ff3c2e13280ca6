// wam-separability predict : steerability per model x perturbation x task group, and (with
// --outcomes) the agreement of hinge loss with the measured steering gain (paper Fig. 7).
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <cmath>
#include <limits>
#include <functional>
#include <optional>

#include "wamsep/version.hpp"
#include "wamsep/pairwise_grouping.hpp"
#include "wamsep/steerability.hpp"
#include "analysis/sweep_warnings.hpp"
#include "cli/calibration.hpp"
#include "cli/command.hpp"
#include "cli/rank_output.hpp"
#include "cli/output_option.hpp"
#include "io/atomic_output.hpp"
#include "cli/metric_options.hpp"
#include "cli/pairwise_output.hpp"
#include "cli/report_parts.hpp"
#include "cli/verdict_output.hpp"
#include "io/csv_reader.hpp"
#include "io/input_file.hpp"
#include "wamsep/error.hpp"

namespace wam::cli {

namespace {

struct CaseFile {
  std::vector<analysis::SteeringCase> cases;
  std::string summary;  // the file's `summary` column (pairwise's OUT_pairs.csv), or "" without one
};

CaseFile read_cases(const std::string& path) {
  const auto csv = io::CsvTable::read(path);
  csv.require({"model", "perturbation", "source_task", "target_task", "hinge_loss"}, "--cases");
  CaseFile file;
  // p_value and n_pairs are optional (pairwise's OUT_pairs.csv has them): without them nothing
  // can be called steerable.
  for (std::size_t r = 0; r < csv.rows(); ++r) {
    constexpr double kMaxPairs = 9.007199254740992e15;  // 2^53: every whole number below it is exact in a double
    file.cases.push_back({csv.text(r, "model"), csv.text(r, "perturbation"), csv.text(r, "source_task"),
                          csv.text(r, "target_task"),
                          csv.number_in(r, "hinge_loss", 0.0, std::numeric_limits<double>::max(), "a hinge loss (a number >= 0)"),
                          csv.has("p_value") ? csv.number_in(r, "p_value", 0.0, 1.0, "a p-value in [0, 1]")
                                             : std::numeric_limits<double>::quiet_NaN(),
                          csv.has("n_pairs") ? static_cast<std::int64_t>(csv.number_in(r, "n_pairs", 0.0, kMaxPairs, "a number of pairs "
                                                                                         "(a whole number >= 0)", true))
                                             : -1});
    if (!csv.has("summary")) continue;
    const auto& summary = csv.text(r, "summary");
    if (r > 0 && summary != file.summary)
      throw InputError(fmt::format("{}: column 'summary' holds both '{}' and '{}'; one summary per file", path, file.summary, summary));
    file.summary = summary;
  }
  return file;
}

}  // namespace

int run_predict(const std::vector<std::string>& args) {
  MetricCliOptions metric;
  std::string cases_path, outcomes_path, output;
  double threshold = analysis::kDefaultSteerableThreshold;
  std::string summary_name = "best-cell", link = "significant";
  bool markdown = false;
  VerdictCli verdict;
  po::options_description options("predict options");
  metric.add_to(options);
  verdict.add_to(options);
  options.add_options()("summary", po::value(&summary_name)->default_value(summary_name),
                        "pair summary of the groups: best-cell, best-layer or mean (with --cases: the file's, its column 'summary')")(
      "rule", po::value(&link)->default_value(link), "grouping rule: significant or threshold (see groups --help)");
  options.add_options()("cases", po::value(&cases_path),
                        "CSV with model, perturbation, source_task, target_task, hinge_loss[, p_value, n_pairs, summary] instead "
                        "of dumps: pairwise's OUT_pairs.csv gives the groups and predictions of the dumps themselves")(
      "outcomes", po::value(&outcomes_path),
      "CSV with model, perturbation, source_task, target_task, success_unsteered, success_steered[, n_trials]")(
      "threshold", number_value(&threshold), "largest mean pooled hinge loss predicted steerable (and inside a group)")(
      "output,o", po::value(&output),
      "write OUT.csv and OUT.json (the predictions and the options); with --outcomes also OUT_calibration.csv, OUT_outcomes.csv "
      "and OUT_predictors.csv; from dumps also OUT_verdicts.csv (verdicts per controller)")(
      "markdown", po::bool_switch(&markdown), "print Markdown tables");
  po::variables_map values;
  if (!parse_options("predict", "[FILE...] [--cases CSV] [--outcomes CSV] [options]", options, "files", args, values))
    return kExitOk;
  auto rule = grouping_rule(summary_name, threshold, link, metric);
  verdict.prepare();
  verdict.options.alpha = metric.alpha;

  const std::vector<std::string> suffixes = {".csv", ".json", "_calibration.csv", "_outcomes.csv", "_predictors.csv", "_verdicts.csv"};
  output = output_prefix(output, suffixes);
  if (values.count("output")) check_output_option(output, OutputKind::prefix, suffixes);
  io::refuse_output_over_input("-o", output, suffixes, [&] { auto in = metric.files; in.push_back(cases_path); in.push_back(outcomes_path); return in; }());
  // A CSV that cannot be read stops the run before the sweep (and before its warnings).
  for (const std::string* path : {&cases_path, &outcomes_path})
    if (!path->empty())
      if (auto refusal = io::refuse_input_file(*path, "a CSV file")) throw InputError(*refusal);
  std::vector<analysis::SteeringCase> cases, all_pairs;
  std::size_t partial_cases = 0;
  RunRecord record;  // of the sweep, without --cases
  // What follows the cases: the predictions, the calibration, the files and the text; `steering`:
  // the verdicts per controller (from dumps only).
  auto finish = [&](const std::function<const SteeringVerdicts*(const std::vector<analysis::GroupPrediction>&)>& verdicts_of) {
    const auto predictions = analysis::predict_groups(cases, threshold, metric.alpha);
    const SteeringVerdicts* steering = verdicts_of(predictions);
    const auto calibration =
        outcomes_path.empty() ? std::optional<Calibration>{}
                              : calibrate(all_pairs, outcomes_path, metric.alpha, outcome_predictors(all_pairs, threshold, steering),
                                          verdict.gain_threshold);
    if (!this_rank_writes()) return;  // rank 0 of an MPI job writes and prints
    if (!output.empty()) {
      auto metadata = cases_path.empty() ? metric.metadata("predict", record)
                                         : io::Metadata{{"tool", kToolVersion},
                                                        {"command", "predict"},
                                                        {"cases", cases_path},
                                                        {"summary", analysis::pair_summary_name(rule.summary)},
                                                        {"grouping_rule", analysis::link_rule_name(rule.link)},
                                                        {"explicit_group_cases", static_cast<std::int64_t>(partial_cases)}};
      const auto table = prediction_table(predictions);
      io::OutputSet set;
      add_prediction_outputs(set, output, table, verdict.with_options(prediction_metadata(metadata, threshold, metric.alpha)),
                             calibration ? &*calibration : nullptr, steering ? &steering->table : nullptr);
      set.write();
    }
    if (partial_cases > 0)
      fmt::print("{} of the cases do not make a whole task x task matrix for their model and perturbation: taken as given, "
                 "each source task with its targets as one group\n",
                 partial_cases);
    fmt::print("{}", prediction_text(predictions, threshold, metric.alpha, markdown));
    if (steering) fmt::print("\n{}", steering->text);
    if (calibration) fmt::print("\n{}", calibration_text(*calibration, markdown));
    if (calibration && !calibration->predictors.empty()) fmt::print("\n{}", predictor_calibration_text(*calibration, markdown));
  };
  if (!cases_path.empty()) {
    auto file = read_cases(cases_path);
    if (!file.summary.empty()) {
      auto given = rule.summary;
      try {
        given = analysis::parse_pair_summary(file.summary);
      } catch (const ParameterError&) {
        throw InputError(fmt::format("{}: column 'summary': '{}' is not best-cell, best-layer or mean", cases_path, file.summary));
      }
      if (values["summary"].defaulted()) rule.summary = given;
      else if (given != rule.summary)
        throw UsageError(fmt::format("--summary {}: {} holds {} losses (column 'summary')", summary_name, cases_path, file.summary));
    }
    all_pairs = std::move(file.cases);
    // The same groups as a run on the dumps: every model x perturbation that the file spells out
    // as a whole task x task matrix is grouped by the rule; other cases are explicit groups.
    const auto split = analysis::matrices_from_cases(all_pairs, rule.summary);
    std::vector<analysis::MatrixGrouping> groupings;  // pointing into split.matrices
    for (const auto& m : split.matrices) {
      if (rule.link == analysis::LinkRule::significant && !m.has_null)
        throw InputError(fmt::format("{}: no p_value for model '{}', perturbation '{}': --rule significant needs each pair's "
                                     "p-value (pairwise with --permutations > 0), or use --rule threshold",
                                     cases_path, m.model, m.perturbation));
      groupings.push_back(analysis::group_matrix(m, rule));
    }
    cases = group_cases(groupings, rule.summary);
    partial_cases = split.partial.size();
    cases.insert(cases.end(), split.partial.begin(), split.partial.end());
    // The paired-contrast verdicts need the dumps' contrasts, which --cases does not hold.
    finish([](const std::vector<analysis::GroupPrediction>&) -> const SteeringVerdicts* { return nullptr; });
  } else {
    const auto metric_options = metric.metric();
    const auto dumps = metric.open_dumps();
    const auto sweep = run_pairwise_sweep(metric, metric_options, dumps);
    record = sweep.record;
    const auto groupings = analysis::group_matrices(dumps, sweep.groups, sweep.run.matrices, rule);
    cases = group_cases(groupings, rule.summary);
    all_pairs = matrix_cases(sweep.run.matrices, rule.summary);
    std::optional<SteeringVerdicts> steering;
    finish([&](const std::vector<analysis::GroupPrediction>& predictions) {
      steering = steering_verdicts(dumps, sweep.groups, sweep.run, predictions, verdict, markdown);
      return &*steering;
    });
  }
  return kExitOk;
}

}  // namespace wam::cli
