#pragma once
// Pieces of the separability / pairwise / predict commands that `analyze` reuses, so that its
// report holds exactly the numbers of the separate subcommands.
#include <string>
#include <vector>

#include "analysis/pairwise.hpp"
#include "analysis/steerability.hpp"
#include "analysis/sweep_table.hpp"
#include "cli/metric_options.hpp"
#include "io/output_set.hpp"
#include "io/result_table.hpp"

namespace wam::cli {

std::string separability_summary_text(const std::vector<analysis::SetSummary>& summaries, bool markdown);
// OUT.csv, OUT.json and OUT.h5 as members of the set (the tables must outlive its write()).
void add_sweep_outputs(io::OutputSet& set, const std::string& prefix, const io::ResultTable& rows,
                       const io::Metadata& metadata, const std::vector<io::Array>& arrays);
analysis::PairwiseRun run_pairwise_sweep(MetricCliOptions& metric, const io::DumpSet& dumps,
                                         std::vector<analysis::TaskGroup>& groups);
io::ResultTable prediction_table(const std::vector<analysis::GroupPrediction>& predictions);
// The options with the threshold and the rule.
io::Metadata prediction_metadata(io::Metadata metadata, double threshold);
std::string prediction_text(const std::vector<analysis::GroupPrediction>& predictions, double threshold, bool markdown);

}  // namespace wam::cli
