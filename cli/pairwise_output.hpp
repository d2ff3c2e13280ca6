#pragma once
// Printing and files of the pairwise matrices and the task groups, shared by pairwise, groups
// and analyze.
#include <string>
#include <vector>

#include "analysis/pairwise_tables.hpp"
#include "wamsep/pairwise.hpp"
#include "wamsep/pairwise_grouping.hpp"
#include "wamsep/steerability.hpp"
#include "wamsep/task_grouping.hpp"
#include "io/output_set.hpp"
#include "io/result_table.hpp"
#include "cli/command.hpp"
#include "cli/metric_options.hpp"

namespace wam::cli {

std::string matrix_text(const analysis::PairwiseMatrix& matrix, analysis::PairSummary summary, bool markdown);

// The tables and matrices of a pairwise run (analysis/pairwise_tables.hpp).
using analysis::pair_cases_table;
using analysis::pairwise_tables;
using analysis::PairwiseTables;
// The seven files as members of the set (the tables must outlive its write()).
void add_pairwise_outputs(io::OutputSet& set, const std::string& prefix, const PairwiseTables& tables,
                          const io::Metadata& metadata);

// The groups themselves: analysis::group_matrices (wamsep/pairwise_grouping.hpp).
using analysis::GroupingRule;
using Grouping = analysis::MatrixGrouping;
std::string grouping_text(const std::vector<Grouping>& groupings, const GroupingRule& rule, bool markdown);
io::ResultTable grouping_table(const std::vector<Grouping>& groupings, const GroupingRule& rule);
// The options with the rule.
io::Metadata grouping_metadata(io::Metadata metadata, const GroupingRule& rule);
// --summary, --threshold, --rule of groups and analyze.
void add_grouping_options(po::options_description& options, std::string& summary, double& threshold, std::string& link);
// Throws UsageError naming the option; --rule significant with --permutations 0 is one.
GroupingRule grouping_rule(const std::string& summary, double threshold, const std::string& link, const MetricCliOptions& metric);
// Every (task, task) of every matrix as a case, with the pooled loss of the summary (what --outcomes matches).
std::vector<analysis::SteeringCase> matrix_cases(const std::vector<analysis::PairwiseMatrix>& matrices, analysis::PairSummary summary);
// Source -> member cases of every group, with the pooled loss of the summary.
std::vector<analysis::SteeringCase> group_cases(const std::vector<Grouping>& groupings, analysis::PairSummary summary);

}  // namespace wam::cli
