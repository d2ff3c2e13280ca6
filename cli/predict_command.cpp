// wam-separability predict : steerability per model x perturbation x task group, and (with
// --outcomes) the agreement of hinge loss with the measured steering gain (paper Fig. 7).
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <cmath>
#include <limits>
#include <map>
#include <tuple>

#include "wamsep/steerability.hpp"
#include "analysis/sweep_warnings.hpp"
#include "cli/command.hpp"
#include "cli/output_option.hpp"
#include "io/atomic_output.hpp"
#include "cli/metric_options.hpp"
#include "cli/pairwise_output.hpp"
#include "cli/report_parts.hpp"
#include "cli/text_table.hpp"
#include "io/csv_reader.hpp"
#include "io/input_file.hpp"
#include "wamsep/error.hpp"

namespace wam::cli {

namespace {

using CaseKey = std::tuple<std::string, std::string, std::string, std::string>;

std::vector<analysis::SteeringCase> read_cases(const std::string& path) {
  const auto csv = io::CsvTable::read(path);
  csv.require({"model", "perturbation", "source_task", "target_task", "hinge_loss"}, "--cases");
  std::vector<analysis::SteeringCase> cases;
  // p_value and n_pairs are optional (pairwise's OUT_pairs.csv has them): without them nothing
  // can be called steerable.
  for (std::size_t r = 0; r < csv.rows(); ++r)
    cases.push_back({csv.text(r, "model"), csv.text(r, "perturbation"), csv.text(r, "source_task"),
                     csv.text(r, "target_task"), csv.number(r, "hinge_loss"),
                     csv.has("p_value") ? csv.number(r, "p_value") : std::numeric_limits<double>::quiet_NaN(),
                     csv.has("n_pairs") ? static_cast<std::int64_t>(csv.number(r, "n_pairs")) : -1});
  return cases;
}

std::vector<analysis::Outcome> read_outcomes(const std::string& path) {
  const auto csv = io::CsvTable::read(path);
  csv.require({"model", "perturbation", "source_task", "target_task", "success_unsteered", "success_steered"}, "--outcomes");
  std::vector<analysis::Outcome> outcomes;
  for (std::size_t r = 0; r < csv.rows(); ++r)
    outcomes.push_back({csv.text(r, "model"), csv.text(r, "perturbation"), csv.text(r, "source_task"),
                        csv.text(r, "target_task"), csv.number(r, "success_unsteered"), csv.number(r, "success_steered"),
                        csv.has("n_trials") ? csv.number(r, "n_trials") : 0.0});
  return outcomes;
}

}  // namespace

int run_predict(const std::vector<std::string>& args) {
  MetricCliOptions metric;
  std::string cases_path, outcomes_path, output;
  double threshold = analysis::kDefaultSteerableThreshold;
  std::string summary_name = "best-cell", link = "significant";
  bool markdown = false;
  po::options_description options("predict options");
  metric.add_to(options);
  options.add_options()("summary", po::value(&summary_name)->default_value(summary_name),
                        "pair summary of the groups: best-cell, best-layer or mean")(
      "rule", po::value(&link)->default_value(link), "grouping rule: significant or threshold (see groups --help)");
  options.add_options()("cases", po::value(&cases_path),
                        "CSV with model, perturbation, source_task, target_task, hinge_loss (e.g. pairwise's OUT_pairs.csv) "
                        "instead of dumps")(
      "outcomes", po::value(&outcomes_path),
      "CSV with model, perturbation, source_task, target_task, success_unsteered, success_steered[, n_trials]")(
      "threshold", number_value(&threshold), "largest mean pooled hinge loss predicted steerable (and inside a group)")(
      "output,o", po::value(&output), "write OUT.csv and OUT.json (the predictions and the options)")(
      "markdown", po::bool_switch(&markdown), "print Markdown tables");
  po::variables_map values;
  if (!parse_options("predict", "[FILE...] [--cases CSV] [--outcomes CSV] [options]", options, "files", args, values))
    return kExitOk;
  const auto rule = grouping_rule(summary_name, threshold, link, metric);

  const std::vector<std::string> suffixes = {".csv", ".json"};
  output = output_prefix(output, suffixes);
  if (values.count("output")) check_output_option(output, OutputKind::prefix, suffixes);
  io::refuse_output_over_input("-o", output, suffixes, [&] { auto in = metric.files; in.push_back(cases_path); in.push_back(outcomes_path); return in; }());
  // A CSV that cannot be read stops the run before the sweep (and before its warnings).
  for (const std::string* path : {&cases_path, &outcomes_path})
    if (!path->empty())
      if (auto refusal = io::refuse_input_file(*path, "a CSV file")) throw InputError(*refusal);
  std::vector<analysis::SteeringCase> cases, all_pairs;
  RunRecord record;  // of the sweep, without --cases
  if (!cases_path.empty()) {
    cases = read_cases(cases_path);
    all_pairs = cases;
  } else {
    metric.metric();
    const auto dumps = metric.open_dumps();
    const auto sweep = run_pairwise_sweep(metric, dumps);
    record = sweep.record;
    const auto groupings = analysis::group_matrices(dumps, sweep.groups, sweep.run.matrices, rule);
    cases = group_cases(groupings, rule.summary);
    for (const auto& g : groupings) {
      const auto& m = *g.matrix;
      for (std::size_t i = 0; i < m.tasks.size(); ++i)
        for (std::size_t j = 0; j < m.tasks.size(); ++j)
          all_pairs.push_back({m.model, m.perturbation, m.tasks[i], m.tasks[j], m.summary(rule.summary)(i, j)});
    }
  }
  const auto predictions = analysis::predict_groups(cases, threshold, metric.alpha);
  if (!output.empty()) {
    auto metadata = cases_path.empty() ? metric.metadata("predict", record)
                                       : io::Metadata{{"tool", "wam-separability 0.1.0"}, {"command", "predict"}, {"cases", cases_path}};
    const auto table = prediction_table(predictions);
    io::OutputSet set;
    set.csv_and_json(output, table, prediction_metadata(metadata, threshold, metric.alpha));
    set.write();
  }
  fmt::print("{}", prediction_text(predictions, threshold, metric.alpha, markdown));
  if (outcomes_path.empty()) return kExitOk;

  std::map<CaseKey, double> hinge_of;
  for (const auto& c : all_pairs) hinge_of[{c.model, c.perturbation, c.source_task, c.target_task}] = c.hinge_loss;
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> by_model;
  std::vector<double> hinge, gain;
  for (const auto& o : read_outcomes(outcomes_path)) {
    const auto it = hinge_of.find({o.model, o.perturbation, o.source_task, o.target_task});
    if (it == hinge_of.end())
      throw InputError(fmt::format("{}: no hinge loss for model '{}', perturbation '{}', {} -> {}", outcomes_path, o.model,
                                   o.perturbation, o.source_task, o.target_task));
    hinge.push_back(it->second);
    gain.push_back(o.success_steered - o.success_unsteered);
    by_model[o.model].first.push_back(it->second);
    by_model[o.model].second.push_back(o.success_steered - o.success_unsteered);
  }
  TextTable table({"model", "n", "pearson r", "spearman rho", "gain = a + b * hinge", "LOO RMSE"}, {false, true, true, true, false, true});
  const auto correlate = [](const std::vector<double>& h, const std::vector<double>& g) {
    try {
      return analysis::correlate(h, g);
    } catch (const InputError& error) {
      throw InputError(fmt::format("--outcomes: {}", error.what()));
    }
  };
  auto add = [&](const std::string& name, const std::vector<double>& h, const std::vector<double>& g) {
    const auto r = correlate(h, g);
    table.add_row({name, std::to_string(r.n), fmt::format("{:.3f}", r.pearson_r), fmt::format("{:.3f}", r.spearman_rho),
                   fmt::format("{:.4f} + {:.4f} * hinge", r.intercept, r.slope), fmt::format("{:.4f}", r.loo_rmse)});
  };
  if (by_model.size() > 1)
    for (const auto& [model, data] : by_model)
      if (data.first.size() >= 3) add(model, data.first, data.second);
  add("all", hinge, gain);
  fmt::print("\nhinge loss against steering gain (success_steered - success_unsteered):\n{}", table.render(markdown));
  return kExitOk;
}

}  // namespace wam::cli
