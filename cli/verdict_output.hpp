#pragma once
// Verdicts per controller and advice (analysis/controller_verdicts.hpp) for predict and analyze:
// their options, the run's transfer links and verdicts, the verdict table with the chosen
// predictor's column, the text, and the predictors --outcomes calibrates side by side.
#include <string>
#include <vector>

#include "analysis/controller_verdicts.hpp"
#include "cli/calibration.hpp"
#include "cli/command.hpp"
#include "wamsep/steerability.hpp"

namespace wam::cli {

// --predictor: what the headline verdict rests on. contrast: the paired-contrast verdicts (ActAdd
// own or by transfer); hinge: the paper's rule (the task is a target of a steerable hinge group).
enum class PredictorChoice { contrast, hinge };

struct VerdictCli {
  analysis::VerdictOptions options;
  analysis::ReachOptions reach_options;
  std::string reach_path;  // --reach: "" without
  std::vector<analysis::ReachMeasure> reach;  // its measures, read by prepare()
  std::string predictor = "contrast";
  double gain_threshold = kDefaultGainThreshold;
  void add_to(po::options_description& options);
  PredictorChoice choice() const;  // throws UsageError naming --predictor
  void check() const;              // throws UsageError naming the option out of range
  void prepare();                  // check(), then reads --reach (InputError naming the file), before any work
  // `metadata` with these options appended (the output files record what produced them).
  io::Metadata with_options(io::Metadata metadata) const;
};

struct SteeringVerdicts {
  std::vector<analysis::TransferRow> transfer_rows;  // point into the run's results
  std::vector<analysis::TransferLink> links;
  std::vector<analysis::TransferGroup> groups;
  std::vector<analysis::ControllerVerdict> verdicts;
  std::vector<analysis::ReachMeasure> reach;  // --reach's measures (empty without)
  analysis::ReachOptions reach_options;
  io::ResultTable table;  // verdict_table + hinge_rule_verdict, predictor, verdict
  std::string text;       // Markdown-ready: the verdicts and the advice
};
SteeringVerdicts steering_verdicts(const io::DumpSet& dumps, const std::vector<analysis::TaskGroup>& groups,
                                   const analysis::PairwiseRun& run, const std::vector<analysis::GroupPrediction>& hinge,
                                   const VerdictCli& cli, bool markdown);

// The predictors of --outcomes: hinge (the pooled loss of every (source, target), steerable where it
// is <= threshold) and, with verdicts, contrast (own: consistency at the ActAdd cell; from a source:
// its consistency times cos^2 with the target's mean contrast; steerable as the activation-only
// verdicts say) and, with --reach, reach (the measured reach of the cases replayed on the model;
// steerable as the verdicts joined to it say).
std::vector<Predictor> outcome_predictors(const std::vector<analysis::SteeringCase>& pairs, double hinge_threshold,
                                          const SteeringVerdicts* verdicts);

}  // namespace wam::cli
