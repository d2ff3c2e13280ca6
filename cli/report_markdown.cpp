#include "cli/report_markdown.hpp"

#include <algorithm>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <set>

#include "cli/pairwise_output.hpp"
#include "cli/report_parts.hpp"
#include "analysis/sweep_warnings.hpp"
#include "io/printable_text.hpp"

namespace wam::cli {
namespace {

// A file name for a Markdown link: every byte but unreserved ones percent-encoded (RFC 3986).
std::string link_target(const std::string& path) {
  std::string out;
  for (unsigned char c : path) {
    if (std::isalnum(c) || std::string_view("-._~/").find(static_cast<char>(c)) != std::string_view::npos) out += static_cast<char>(c);
    else out += fmt::format("%{:02X}", c);
  }
  return out;
}

// Letters, digits and -._ kept, anything else '-': a file name made of model / task names.
std::string file_slug(const std::string& text) {
  std::string out;
  for (unsigned char c : text) out += std::isalnum(c) || c == '-' || c == '.' || c == '_' ? static_cast<char>(c) : '-';
  return out;
}

// The figures whose names start with `prefix` (figures/...), as Markdown images.
std::string embed(const std::vector<std::string>& figures, const std::string& prefix, const std::string& what) {
  std::string text;
  for (const auto& figure : figures)
    if (figure.starts_with(prefix) && figure.ends_with(".png"))
      text += fmt::format("![{}: {}]({})\n\n", what, io::printable(figure.substr(8)), link_target(figure));
  return text;
}

const analysis::GroupPrediction* prediction_of(const std::vector<analysis::GroupPrediction>& predictions,
                                               const analysis::PairwiseMatrix& m, const std::string& source) {
  for (const auto& p : predictions)
    if (p.model == m.model && p.perturbation == m.perturbation && p.source_task == source) return &p;
  return nullptr;
}

std::string task_list(const std::vector<std::string>& tasks) {
  std::vector<std::string> shown;
  for (const auto& t : tasks) shown.push_back(io::printable(t));
  return fmt::format("{}", fmt::join(shown, ", "));
}

struct NextSteps {
  std::string text;
  std::vector<std::string> commands;
  std::size_t steerable = 0;
};

NextSteps next_steps(const ReportContent& c) {
  NextSteps steps;
  for (const auto& g : c.groupings) {
    const auto& m = *g.matrix;
    std::string lines;
    std::vector<std::string> others;
    for (std::size_t k = 0; k < g.groups.groups.size(); ++k) {
      const int source = g.groups.sources[k];
      const auto* p = prediction_of(c.predictions, m, m.tasks[source]);
      if (!p) continue;
      if (!p->steerable) {
        others.push_back(fmt::format("{} ({}: {})", task_list(p->targets), p->verdict, io::printable(p->reason)));
        continue;
      }
      ++steps.steerable;
      // The best layers by the group's worst loss with the source, those at or below the threshold.
      const auto ranking = analysis::group_layer_ranking(m, g.groups.groups[k], source);
      std::vector<int> layers;
      std::vector<std::string> losses;
      for (std::size_t i = 0; i < std::min(kLayersToSteer, ranking.size()); ++i)
        if (i == 0 || ranking[i].worst_member_loss <= c.rule.threshold)
          layers.push_back(ranking[i].layer), losses.push_back(fmt::format("{:.3f}", ranking[i].worst_member_loss));
      lines += fmt::format("- **steerable**: tasks {} from source task **{}** (mean pooled loss {:.3f}, q = {:.3g})", task_list(p->targets),
                           io::printable(p->source_task), p->mean_hinge, p->q_value);
      if (!layers.empty()) {
        lines += fmt::format("; steer at layer{} {} (the group's worst pooled loss with the source there, mean over timesteps: {})",
                             layers.size() > 1 ? "s" : "", fmt::join(layers, ", "), fmt::join(losses, ", "));
        if (ranking.front().worst_member_loss > c.rule.threshold)
          lines += fmt::format(": above {} at every layer on average, the group separates at some timesteps only (best cells in the "
                               "pairwise table)", c.rule.threshold);
      }
      lines += ".\n";
      std::sort(layers.begin(), layers.end());
      std::vector<std::string> words{"wam-separability", "basis"};
      std::int64_t rank = kBasisRank;  // at most D (basis refuses more)
      for (const auto& file : c.dumps.files())
        if (file.model == m.model) words.push_back(io::shell_word(file.path)), rank = std::min(rank, file.dim);
      words.insert(words.end(), {"--perturbations", io::shell_word(m.perturbation), "--tasks", io::shell_word(p->source_task)});
      if (!layers.empty()) words.insert(words.end(), {"--layers", fmt::format("{}", fmt::join(layers, ","))});
      words.insert(words.end(), {"-k", std::to_string(rank), "-o", io::shell_word(fmt::format("basis_{}_{}_{}.h5", file_slug(m.model),
                                                                          file_slug(m.perturbation), file_slug(p->source_task)))});
      steps.commands.push_back(fmt::format("{}", fmt::join(words, " ")));
    }
    if (!others.empty()) lines += fmt::format("- not to steer: {}.\n", fmt::join(others, "; "));
    steps.text += fmt::format("**{} / {}**\n\n{}\n", io::printable(m.model), io::printable(m.perturbation), lines);
  }
  return steps;
}

std::string what_to_do(const ReportContent& c) {
  std::string text = "## What this means / what to do next\n\n";
  const auto steps = next_steps(c);
  text += fmt::format(
      "Tasks in one group share one direction of the perturbation: every pooled hinge loss inside the group is at or below "
      "{} and beats its own chance level. A group's **source task** is the member with the lowest mean pooled loss to the "
      "others: its steering directions (the ActAdd vector and the subspace basis built from its D+ / D- pairs) serve the "
      "whole group, so they are built once, from the source, and applied to every member. A group is predicted "
      "**steerable** when its losses are low, beat chance (q <= {}) and rest on at least {} pairs each.\n\n",
      c.rule.threshold, c.rule.alpha, analysis::kFewPairs);
  text += steps.text;
  if (steps.steerable > 0) {
    text += fmt::format(
        "Build the steering bases of the steerable groups (rank {} or D if smaller, one per listed layer and timestep; `basis --help`), "
        "then steer each member of a group with its source's `actadd` vector or subspace `V` at those layers (paths as "
        "given to analyze: run them from the same folder):\n\n```sh\n{}\n```\n\n",
        kBasisRank, fmt::join(steps.commands, "\n"));
  } else {
    text += fmt::format(
        "No group is predicted steerable, so there is nothing to build a basis for yet (the reasons are above). Ways to an "
        "answer: more pairs per task ({} or more for a verdict, more for power against chance), the layers and timesteps "
        "where the separability table below finds low losses (`--layers`, `--timesteps`), and measured steering outcomes "
        "(`--outcomes`) to check the prediction.\n\n",
        analysis::kFewPairs);
  }
  if (c.calibration) {
    const auto& pooled = c.calibration->rows.back();
    text += fmt::format(
        "Measured steering outcomes (`{}`): hinge loss against steering gain, pooled r = {:.3f} (p = {:.3g}, n = {}){}{}. "
        "The paper's Fig. 7 expects a negative r: lower loss, larger gain.\n\n",
        io::printable(c.calibration->outcomes_path), pooled.report.pearson_r, pooled.report.pearson_p, pooled.report.n,
        pooled.caveat.empty() ? "" : "; ", io::printable(pooled.caveat));
  }
  return text;
}

}  // namespace

std::string report_markdown(const ReportContent& c) {
  std::string report = fmt::format("# Separability report\n\nFiles: {}\n\n", io::printable(fmt::format("{}", fmt::join(c.files, ", "))));
  report += what_to_do(c);

  report += "## Separability per task (paper Fig. 2)\n\n";
  report += "first / best / final block: the hinge loss **averaged over the selected timesteps** at the first selected layer, "
            "the layer where that mean is lowest, and the last selected layer; best (layer, t): the single lowest cell. "
            "0 = separable, ~1 = not.";
  if (!c.figures.empty())
    report += " The scatter figures draw each block's projected points at one timestep (the shown task's best cell's t) "
              "and title each panel with the same block mean as this table and the loss at that timestep.";
  report += "\n\n" + separability_summary_text(c.summaries, c.rule.alpha, true);
  report += "\n" + chance_explanation(c.permutations, c.rule.alpha) + "\n";
  report += embed(c.figures, "figures/separability_heatmap_", "hinge loss over layers x timesteps");
  report += embed(c.figures, "figures/separability_scatter_", "first, best and final block");

  report += "## Pairwise pooled hinge loss (paper Fig. 3)\n\n";
  for (const auto& m : c.matrices) report += matrix_text(m, c.rule.summary, true) + "\n";
  report += embed(c.figures, "figures/pairwise_", "pairwise pooled hinge loss, groups outlined");
  report += "## Task groups\n\n" + grouping_text(c.groupings, c.rule, true);
  report += "## Steerability prediction\n\n" + prediction_text(c.predictions, c.threshold, c.rule.alpha, true);
  if (!c.verdicts.empty()) report += "\n## Verdicts per controller (what steering needs)\n\n" + c.verdicts;

  report += "\n## Hinge loss against measured steering gain (paper Fig. 7)\n\n";
  if (c.calibration) {
    report += calibration_text(*c.calibration, true) + "\n";
    if (!c.calibration->predictors.empty()) report += predictor_calibration_text(*c.calibration, true) + "\n";
    report += embed(c.figures, "figures/steerability.png", "hinge loss against steering gain");
  } else {
    report += "No measured outcomes: `analyze ... --outcomes FILE` (columns model, perturbation, source_task, target_task, "
              "success_unsteered, success_steered) adds Pearson r, Spearman rho, their p-values, the fitted line and its "
              "leave-one-out error here, in predict_calibration.csv and predict.json, and with `--figures` the figure.\n\n";
  }

  report += "## Files\n\nseparability.{csv,json,h5}, separability_summary.csv, pairwise.{csv,h5}, pairwise_best-layer.csv, "
            "pairwise_mean.csv, pairwise_best-cell.csv, pairwise_pairs.csv, groups.{csv,json}, predict.{csv,json}";
  if (!c.verdicts.empty()) report += ", pairwise_transfer.csv, pairwise_transfer-groups.csv (with two tasks or more), predict_verdicts.csv";
  if (c.calibration) report += ", predict_calibration.csv, predict_outcomes.csv";
  if (c.calibration && !c.calibration->predictors.empty()) report += ", predict_predictors.csv";
  if (!c.figures.empty()) report += ", figures/ (the PNGs above, drawn by notebooks/report_figures.py)";
  report += ".\n\n## Options\n\n";
  for (const auto& [key, value] : c.options) report += fmt::format("- `{}` = {}\n", key, io::printable(io::value_text(value)));
  report += fmt::format("- `run_id` = {} (shared by every file of this folder)\n", c.run_id);
  return report;
}

}  // namespace wam::cli
