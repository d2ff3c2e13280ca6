#pragma once
// analyze's report.md: what the results mean and what to do next first (the steerable groups, their
// source tasks, the layers to steer and the `basis` commands that build their directions), then
// the tables behind it with the figures embedded, and the options last.
#include <string>
#include <vector>

#include "wamsep/dump_reader.hpp"
#include "wamsep/pairwise.hpp"
#include "wamsep/pairwise_grouping.hpp"
#include "wamsep/steerability.hpp"
#include "analysis/sweep_table.hpp"
#include "cli/calibration.hpp"
#include "io/result_table.hpp"

namespace wam::cli {

struct ReportContent {
  const io::DumpSet& dumps;
  std::vector<std::string> files;                          // as given
  const std::vector<analysis::SetSummary>& summaries;
  const std::vector<analysis::PairwiseMatrix>& matrices;
  const std::vector<analysis::MatrixGrouping>& groupings;
  analysis::GroupingRule rule;
  const std::vector<analysis::GroupPrediction>& predictions;
  double threshold;
  int permutations;
  const Calibration* calibration;                          // null without --outcomes
  std::vector<std::string> figures;                        // rendered files, relative to the report folder ("figures/x.png"); empty without --figures
  io::Metadata options;
  std::string run_id;
  std::string verdicts = {};  // verdicts per controller, their reasons and the advice (cli/verdict_output.hpp), Markdown
};

std::string report_markdown(const ReportContent& content);

// How many layers the next steps name per group (the best by the worst member's loss).
inline constexpr std::size_t kLayersToSteer = 3;
// The rank of the bases the next steps build (the paper's 64; at most the dump's D).
inline constexpr std::int64_t kBasisRank = 64;

}  // namespace wam::cli
