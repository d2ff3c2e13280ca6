#pragma once
// Pieces of the separability / pairwise / predict commands that `analyze` reuses, so that its
// report holds exactly the numbers of the separate subcommands.
#include <string>
#include <vector>

#include "wamsep/pairwise.hpp"
#include "wamsep/steerability.hpp"
#include "analysis/sweep_table.hpp"
#include "cli/metric_options.hpp"
#include "io/output_set.hpp"
#include "io/result_table.hpp"

namespace wam::cli {

std::string separability_summary_text(const std::vector<analysis::SetSummary>& summaries, double alpha, bool markdown);
// What the chance columns mean, in a few sentences under the tables.
std::string chance_explanation(int permutations, double alpha);

// OUT.csv, OUT.json (the options, the rows and what every file holds), OUT.h5 (the rows and the
// arrays) and OUT_summary.csv (one row per task) as members of the set (the tables and arrays
// must outlive its write()).
void add_sweep_outputs(io::OutputSet& set, const std::string& prefix, const io::ResultTable& rows,
                       const io::ResultTable& summary, const io::Metadata& metadata, const io::Hdf5Document& arrays);
// The pairwise sweep of pairwise, groups, predict and analyze, with its progress and warnings;
// `options`: metric.metric(), built (and checked) once by the command before it opens the dumps.
struct PairwiseSweep {
  std::vector<analysis::TaskGroup> groups;
  analysis::PairwiseRun run;
  RunRecord record;  // for MetricCliOptions::metadata
};
PairwiseSweep run_pairwise_sweep(const MetricCliOptions& metric, const analysis::MetricOptions& options, const io::DumpSet& dumps);
io::ResultTable prediction_table(const std::vector<analysis::GroupPrediction>& predictions);
// The options with the threshold, alpha and the rule.
io::Metadata prediction_metadata(io::Metadata metadata, double threshold, double alpha);
std::string prediction_text(const std::vector<analysis::GroupPrediction>& predictions, double threshold, double alpha,
                            bool markdown);

}  // namespace wam::cli
