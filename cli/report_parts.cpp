// The pieces of the separability / pairwise / predict commands that `analyze` reuses
// (cli/report_parts.hpp): summaries, explanations and output sets.
#include "cli/report_parts.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "analysis/sweep_warnings.hpp"
#include "cli/progress.hpp"
#include "cli/rank_output.hpp"
#include "cli/text_table.hpp"

namespace wam::cli {

namespace {

std::string hinge_text(double value) { return fmt::format("{:.3f}", value); }

}  // namespace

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
                       const io::ResultTable& summary, const io::Metadata& metadata, const io::Hdf5Document& arrays) {
  io::require_finite(rows);  // a non-finite number stops the set before any file is written
  io::require_finite(summary);
  set.csv(prefix + ".csv", rows);
  set.json(prefix + ".json", &rows, metadata, {prefix + ".csv", prefix + "_summary.csv", prefix + ".h5"});
  set.hdf5(prefix + ".h5", rows, metadata, &arrays);
  set.csv(prefix + "_summary.csv", summary);
}

io::ResultTable prediction_table(const std::vector<analysis::GroupPrediction>& predictions) {
  std::vector<std::string> model, perturbation, source, target;
  std::vector<std::string> verdict, reason;
  std::vector<double> mean, max, p_value, q_value;
  std::vector<bool> steerable;
  std::vector<std::int64_t> pairs;
  bool has_p = false;
  for (const auto& p : predictions) {
    has_p = has_p || !std::isnan(p.p_value);
    for (const auto& t : p.targets) {  // one row per target: the group's columns repeat
      model.push_back(p.model), perturbation.push_back(p.perturbation), source.push_back(p.source_task), target.push_back(t);
      mean.push_back(p.mean_hinge), max.push_back(p.max_hinge), steerable.push_back(p.steerable);
      // Without a p-value the columns hold 1 (no evidence against chance); `verdict` says why.
      p_value.push_back(std::isnan(p.p_value) ? 1.0 : p.p_value), q_value.push_back(std::isnan(p.q_value) ? 1.0 : p.q_value);
      pairs.push_back(p.min_pairs), verdict.push_back(p.verdict), reason.push_back(p.reason);
    }
  }
  io::ResultTable table;
  table.add("model", "the model", model);
  table.add("perturbation", "the perturbation", perturbation);
  table.add("source_task", "the group's source: the task whose directions would steer (one group per source)", source);
  table.add("target_task", "a target of the group, the source among them (one row per target; the group's columns repeat)", target);
  table.add("mean_hinge_loss", "the group's mean pooled hinge loss from the source to its targets", mean);
  table.add("max_hinge_loss", "the group's largest pooled hinge loss from the source to a target", max);
  table.add("predicted_steerable", "true when the group is predicted steerable (the options' rule)", steerable);
  if (has_p) {
    table.add("p_value", "the group's p-value: the largest of its pooled losses' p-values", p_value);
    table.add("q_value", "Benjamini-Hochberg q-value of p_value over the groups of the run", q_value);
  }
  table.add("min_pairs", "the fewest pairs of any set behind the group", pairs);
  table.add("verdict", "steerable, not steerable or undetermined", verdict);
  table.add("reason", "which test of the rule decided the verdict", reason);
  return table;
}

namespace {

std::string prediction_rule(double threshold, double alpha) {
  return fmt::format("steerable when every set behind the group has >= {} pairs, the mean pooled hinge loss from the source "
                     "to its targets is <= {}, and the group beats chance: its p-value (the largest of its pooled losses' "
                     "p-values) has a Benjamini-Hochberg q-value over the groups of the run <= {}",
                     analysis::kFewPairs, threshold, alpha);
}

}  // namespace

io::Metadata prediction_metadata(io::Metadata metadata, double threshold, double alpha) {
  metadata.emplace_back("threshold", threshold);
  // Once: the metric's options (a sweep) hold alpha already.
  if (std::none_of(metadata.begin(), metadata.end(), [](const auto& entry) { return entry.first == "alpha"; }))
    metadata.emplace_back("alpha", alpha);
  metadata.emplace_back("rule", prediction_rule(threshold, alpha));
  return metadata;
}

std::string prediction_text(const std::vector<analysis::GroupPrediction>& predictions, double threshold, double alpha,
                            bool markdown) {
  TextTable table({"model", "perturbation", "source", "targets", "mean hinge", "max hinge", "q", "predicted", "why"},
                  {false, false, false, false, true, true, true, false, false});
  for (const auto& p : predictions)
    table.add_row({p.model, p.perturbation, p.source_task, fmt::format("{}", fmt::join(p.targets, ", ")),
                   fmt::format("{:.3f}", p.mean_hinge), fmt::format("{:.3f}", p.max_hinge),
                   std::isnan(p.q_value) ? "-" : fmt::format("{:.3g}", p.q_value), p.verdict, p.reason});
  return fmt::format("rule: {}\n{}", prediction_rule(threshold, alpha), table.render(markdown));
}

PairwiseSweep run_pairwise_sweep(const MetricCliOptions& metric, const analysis::MetricOptions& options, const io::DumpSet& dumps) {
  auto selected = metric.task_groups(dumps);
  PairwiseSweep sweep{std::move(selected.groups), {}, {selected.dropped_samples, {}, selected.axes}};
  Progress progress("pairwise", "cells");
  sweep.run = analysis::run_pairwise(dumps, sweep.groups, options,
                                     run_context(metric.threads, [&](std::int64_t done, std::int64_t total) { progress.update(done, total); }));
  progress.finish();
  sweep.record.warnings = metric.note_warnings(dumps, sweep.groups, sweep.run.sets, sweep.run.results);
  return sweep;
}

}  // namespace wam::cli
