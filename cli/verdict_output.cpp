#include "cli/verdict_output.hpp"

#include <algorithm>
#include <fmt/format.h>

#include "cli/reach_input.hpp"
#include "cli/text_table.hpp"
#include "io/printable_text.hpp"
#include "wamsep/error.hpp"

namespace wam::cli {

void VerdictCli::add_to(po::options_description& o) {
  o.add_options()("predictor", po::value(&predictor)->default_value(predictor),
                  "what the headline verdict rests on: contrast (paired-contrast statistics: ActAdd needs a consistent, significant "
                  "mean contrast or a source's vector that transfers) or hinge (the paper's rule: pooled hinge loss <= --threshold)")(
      "min-consistency", number_value(&options.min_consistency),
      "smallest contrast_consistency called ActAdd-steerable (default 0.5; noise gives about 1/N)")(
      "max-residual", number_value(&options.max_residual),
      "largest transfer residual |m_b - gamma* m_a| / |m_b| for which a's vector serves b (default 0.5)")(
      "min-explained", number_value(&options.min_explained),
      "share of the contrasts' energy a basis of k directions must hold (subspace / WA-LQR verdict and advice; default 0.9)")(
      "gain-threshold", number_value(&gain_threshold),
      "with --outcomes: an outcome counts as steerable where its gain is >= this and, with n_trials, its 95 % interval lies "
      "above 0 (default 0.2)")(
      "reach", po::value(&reach_path),
      "a CSV of steers replayed on the model (wamsep.write_reach_table: the share of the action error each removes); where "
      "a task's steer was replayed, its ActAdd verdict also needs the replay to pass --min-reach and --max-clean-change")(
      "min-reach", number_value(&reach_options.min_reach),
      "with --reach: the smallest low end of the reach interval called steerable (default 0.5)")(
      "max-clean-change", number_value(&reach_options.max_clean_change),
      "with --reach: the largest high end of the clean change interval (clean actions moved, in units of the action error; "
      "default 0.5)");
}

PredictorChoice VerdictCli::choice() const {
  if (predictor == "contrast") return PredictorChoice::contrast;
  if (predictor == "hinge") return PredictorChoice::hinge;
  throw UsageError(fmt::format("--predictor: '{}' is not a predictor; expected contrast or hinge", predictor));
}

void VerdictCli::check() const {
  choice();
  const auto& o = options;
  if (!(o.min_consistency >= 0 && o.min_consistency <= 1))
    throw UsageError(fmt::format("--min-consistency: expected a number in [0, 1], got {}", o.min_consistency));
  if (!(o.max_residual >= 0 && o.max_residual <= 1))
    throw UsageError(fmt::format("--max-residual: expected a number in [0, 1], got {}", o.max_residual));
  if (!(o.min_explained > 0 && o.min_explained <= 1))
    throw UsageError(fmt::format("--min-explained: expected a number in (0, 1], got {}", o.min_explained));
  if (!(gain_threshold >= -1 && gain_threshold <= 1))
    throw UsageError(fmt::format("--gain-threshold: expected a number in [-1, 1], got {}", gain_threshold));
  if (!(reach_options.min_reach >= -1 && reach_options.min_reach <= 1))
    throw UsageError(fmt::format("--min-reach: expected a number in [-1, 1], got {}", reach_options.min_reach));
  if (!(reach_options.max_clean_change >= 0))
    throw UsageError(fmt::format("--max-clean-change: expected a number >= 0, got {}", reach_options.max_clean_change));
}

void VerdictCli::prepare() {
  check();
  if (!reach_path.empty()) reach = read_reach(reach_path);
}

io::Metadata VerdictCli::with_options(io::Metadata metadata) const {
  metadata.emplace_back("predictor", predictor);
  metadata.emplace_back("min_consistency", options.min_consistency);
  metadata.emplace_back("max_residual", options.max_residual);
  metadata.emplace_back("min_explained", options.min_explained);
  metadata.emplace_back("reach", reach_path.empty() ? std::string("none") : reach_path);
  if (!reach_path.empty()) {
    metadata.emplace_back("min_reach", reach_options.min_reach);
    metadata.emplace_back("max_clean_change", reach_options.max_clean_change);
  }
  return metadata;
}

namespace {

// The reach predictor's value where a replay found no action error: below a steer that removes none (0).
constexpr double kNoActionErrorReach = -1;

bool hinge_steerable(const std::vector<analysis::GroupPrediction>& hinge, const analysis::ControllerVerdict& v) {
  for (const auto& g : hinge)
    if (g.model == v.model && g.perturbation == v.perturbation && g.steerable &&
        std::find(g.targets.begin(), g.targets.end(), v.task) != g.targets.end())
      return true;
  return false;
}

}  // namespace

SteeringVerdicts steering_verdicts(const io::DumpSet& dumps, const std::vector<analysis::TaskGroup>& groups,
                                   const analysis::PairwiseRun& run, const std::vector<analysis::GroupPrediction>& hinge,
                                   const VerdictCli& cli, bool markdown) {
  SteeringVerdicts out;
  out.transfer_rows = analysis::transfer_rows(dumps, groups, run);
  out.links = analysis::transfer_links(out.transfer_rows, cli.options.alpha, cli.options.max_residual);
  out.groups = analysis::transfer_groups(out.links);
  out.verdicts = analysis::controller_verdicts(dumps, groups, run, out.links, cli.options);
  if (!cli.reach_path.empty()) {
    out.reach = cli.reach;
    out.reach_options = cli.reach_options;
    analysis::join_reach(out.verdicts, out.reach, cli.reach_options);
  }
  out.table = analysis::verdict_table(out.verdicts);
  const PredictorChoice choice = cli.choice();
  std::vector<std::string> hinge_verdict, verdict;
  std::vector<std::string> predictor(out.verdicts.size(), cli.predictor);
  for (const auto& v : out.verdicts) {
    const bool h = hinge_steerable(hinge, v);
    hinge_verdict.push_back(h ? "steerable" : "not steerable");
    const bool steer = choice == PredictorChoice::hinge ? h : v.actadd || v.transfer;
    verdict.push_back(steer ? "steerable" : "not steerable");
  }
  out.table.add("hinge_rule_verdict", "the paper's rule: steerable where the task is a target of a steerable hinge group (predict's OUT.csv)",
                hinge_verdict);
  out.table.add("predictor", "what `verdict` rests on (--predictor)", predictor);
  out.table.add("verdict", "the headline verdict: ActAdd (own or by transfer) for --predictor contrast, the hinge rule for hinge", verdict);

  TextTable table({"task", "verdict", "ActAdd (own)", "by transfer", "subspace / WA-LQR", "hinge rule"},
                  {false, false, false, false, false, false});
  std::string last;
  for (std::size_t i = 0; i < out.verdicts.size(); ++i) {
    const auto& v = out.verdicts[i];
    table.add_row({io::printable(v.model + " / " + v.perturbation + " / " + v.task), verdict[i],
                   fmt::format("{} (c = {:.2f}, layer {})", v.actadd_verdict, v.actadd_cell.consistency, v.actadd_cell.layer),
                   v.transfer ? fmt::format("from {} (residual {:.2f})", io::printable(v.transfer_source), v.transfer_residual) : std::string("-"),
                   v.subspace ? fmt::format("steerable (k = {}, layer {})", v.subspace_cell.k, v.subspace_cell.layer) : v.subspace_verdict,
                   hinge_verdict[i]});
  }
  out.text = fmt::format("verdicts per controller (headline: --predictor {}; {}):\n{}", cli.predictor,
                         cli.reach_path.empty() ? "activation-only: a consistent contrast is necessary, not sufficient, so check that "
                                                  "the steer reaches the actions with the model before deploying it"
                                                : "with --reach " + cli.reach_path + ": ActAdd also needs the replayed steer to reach the actions",
                         table.render(markdown));
  out.text += "\nreasons:\n";
  for (const auto& v : out.verdicts)
    out.text += fmt::format("- {} / {} / {}: ActAdd: {}; transfer: {}; subspace: {}\n", io::printable(v.model), io::printable(v.perturbation),
                            io::printable(v.task), v.actadd_reason, v.transfer_reason, v.subspace_reason);
  out.text += "\nadvice:\n" + analysis::advice_text(out.verdicts, out.groups, out.links, cli.options);
  out.text += "\n" + analysis::transfer_group_text(out.groups, out.links, cli.options.alpha, cli.options.max_residual);
  // The reasons and the advice name tasks as the dump spells them: one printable line each
  // (printable is idempotent, so the lines already escaped stay as they are).
  std::string escaped;
  for (std::size_t start = 0; start < out.text.size();) {
    const std::size_t end = std::min(out.text.find('\n', start), out.text.size());
    escaped += io::printable(std::string_view(out.text).substr(start, end - start));
    if (end < out.text.size()) escaped += '\n';
    start = end + 1;
  }
  out.text = std::move(escaped);
  return out;
}

std::vector<Predictor> outcome_predictors(const std::vector<analysis::SteeringCase>& pairs, double hinge_threshold,
                                          const SteeringVerdicts* verdicts) {
  std::vector<Predictor> predictors;
  Predictor hinge{"hinge", fmt::format("the pooled hinge loss of source and target; steerable where <= {} (the paper's rule)", hinge_threshold),
                  {}};
  hinge.higher_is_steerable = false;
  for (const auto& c : pairs)
    hinge.cases[{c.model, c.perturbation, c.source_task, c.target_task}] = {c.hinge_loss, c.hinge_loss <= hinge_threshold};
  predictors.push_back(std::move(hinge));
  if (!verdicts) return predictors;
  Predictor contrast{"contrast",
                     "own: contrast_consistency at the ActAdd cell; from a source: its consistency x cos^2 with the target's mean "
                     "contrast; steerable as the ActAdd / transfer verdicts say",
                     {}};
  auto find = [&](const std::string& model, const std::string& perturbation, const std::string& task) -> const analysis::ControllerVerdict* {
    for (const auto& v : verdicts->verdicts)
      if (v.model == model && v.perturbation == perturbation && v.task == task) return &v;
    return nullptr;
  };
  for (const auto& v : verdicts->verdicts)
    contrast.cases[{v.model, v.perturbation, v.task, v.task}] = {v.actadd_cell.consistency, v.actadd_activation};
  for (const auto& l : verdicts->links) {
    const auto* source = find(l.model, l.perturbation, l.source);
    if (!source) continue;
    const double cos = std::max(l.cosine, 0.0);
    contrast.cases[{l.model, l.perturbation, l.source, l.target}] = {source->actadd_cell.consistency * cos * cos,
                                                                    source->actadd_activation && l.links};
  }
  predictors.push_back(std::move(contrast));
  if (verdicts->reach.empty()) return predictors;
  Predictor reach{"reach",
                  fmt::format("the replayed steer's reach (--reach) where it was measured ({} where the replay found no action error: "
                              "a steer there only adds error); steerable where the activation verdict holds and the replay passes "
                              "--min-reach and --max-clean-change",
                              kNoActionErrorReach),
                  {}};
  const auto value = [](const analysis::ReachMeasure& m) { return m.no_action_error ? kNoActionErrorReach : m.reach; };
  for (const auto& v : verdicts->verdicts)
    if (v.actadd_reach_known) reach.cases[{v.model, v.perturbation, v.task, v.task}] = {value(v.actadd_reach), v.actadd};
  for (const auto& l : verdicts->links) {
    const auto* source = find(l.model, l.perturbation, l.source);
    const auto* m = analysis::find_reach(verdicts->reach, l.model, l.perturbation, l.source, l.target, l.layer);
    if (!source || !m || l.source == l.target) continue;
    const bool steer = source->actadd_activation && l.links && analysis::test_reach(*m, verdicts->reach_options).passes;
    reach.cases[{l.model, l.perturbation, l.source, l.target}] = {value(*m), steer};
  }
  predictors.push_back(std::move(reach));
  return predictors;
}

}  // namespace wam::cli
