#pragma once
// Printing and files of the pairwise matrices and the task groups, shared by pairwise, groups
// and analyze.
#include <string>
#include <vector>

#include "analysis/pairwise.hpp"
#include "analysis/steerability.hpp"
#include "analysis/task_grouping.hpp"
#include "io/output_set.hpp"
#include "io/result_table.hpp"

namespace wam::cli {

std::string matrix_text(const analysis::PairwiseMatrix& matrix, analysis::PairSummary summary, bool markdown);

// OUT.csv (every set x layer x timestep), OUT_best-layer.csv and OUT_mean.csv (the matrices),
// OUT_pairs.csv (model, perturbation, source_task, target_task, hinge_loss, best_layer: the
// input format of `predict`), OUT.h5 (the full [task, task, layer, timestep] arrays).
struct PairwiseTables {
  io::ResultTable rows, best_layer, mean, pairs;
  std::vector<io::Array> arrays;
};
PairwiseTables pairwise_tables(const io::DumpSet& dumps, const std::vector<analysis::TaskGroup>& groups,
                               const analysis::PairwiseRun& run);
// The five files as members of the set (the tables must outlive its write()).
void add_pairwise_outputs(io::OutputSet& set, const std::string& prefix, const PairwiseTables& tables,
                          const io::Metadata& metadata);
io::ResultTable pair_cases_table(const std::vector<analysis::PairwiseMatrix>& matrices, analysis::PairSummary summary);

struct Grouping {
  const analysis::PairwiseMatrix* matrix;
  analysis::TaskGroupSet groups;
  double planted_ari = -2;  // adjusted Rand index against the planted groups, when the dump has them
};
std::vector<Grouping> group_all(const io::DumpSet& dumps, const std::vector<analysis::TaskGroup>& groups,
                                const std::vector<analysis::PairwiseMatrix>& matrices, analysis::PairSummary summary,
                                double threshold);
std::string grouping_text(const std::vector<Grouping>& groupings, analysis::PairSummary summary, double threshold,
                          bool markdown);
io::ResultTable grouping_table(const std::vector<Grouping>& groupings, analysis::PairSummary summary);
// The options with the threshold and the summary.
io::Metadata grouping_metadata(io::Metadata metadata, double threshold, analysis::PairSummary summary);
// Source -> member cases of every group, with the pooled loss of the summary.
std::vector<analysis::SteeringCase> group_cases(const std::vector<Grouping>& groupings, analysis::PairSummary summary);

}  // namespace wam::cli
