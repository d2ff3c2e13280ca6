#pragma once
// Transfer between tasks (docs/method.md, "Transfer between tasks"): for every ordered task pair
// (source, target) of a pairwise run, at every (layer, timestep), how the source's mean contrast
// serves the target (cosine, norm ratio, best scale gamma*, residual, with a sign-flip p-value of
// the cosine), and the vector-transfer groups formed on them, beside the pooled-hinge groups.
#include <string>
#include <vector>

#include "wamsep/pairwise.hpp"
#include "io/result_table.hpp"

namespace wam::analysis {

// A source's vector serves a target when, at some (layer, timestep), its cosine beats chance (q <=
// alpha, Benjamini-Hochberg over every transfer row of the run) and the residual after the best scale
// is at most this: |m_b - gamma* m_a| <= 0.5 |m_b| removes at least 75 % of the target's mean
// contrast energy.
inline constexpr double kDefaultTransferResidual = 0.5;

struct TransferRow {
  std::string model, perturbation, source, target;
  int layer = 0;
  double timestep = 0;
  const ContrastTransfer* transfer = nullptr;
  double source_consistency = 0, target_consistency = 0;
  double q_cosine = 1;
};
std::vector<TransferRow> transfer_rows(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups, const PairwiseRun& run);

// One ordered pair's best cell: the significant cell (q <= alpha) of smallest residual; `links`
// when that residual is <= the threshold. Without a significant cell: the cell of smallest
// residual, links false.
struct TransferLink {
  std::string model, perturbation, source, target;
  int layer = 0;
  double timestep = 0;
  double cosine = 0, norm_ratio = 0, gamma = 0, residual = 1, residual_unit = 1, q_cosine = 1;
  bool links = false;
};
std::vector<TransferLink> transfer_links(const std::vector<TransferRow>& rows, double alpha, double max_residual);

// Vector-transfer groups per (model, perturbation): complete linkage (every member's vector serves
// every other member, both ways), merging the pair of groups of smallest worst residual first. The
// source of a group is the member whose vector leaves the smallest worst residual on the others.
struct TransferGroup {
  std::string model, perturbation, source;
  std::vector<std::string> members;
  double worst_residual = 0;  // of the source's vector on the members (0 for a group of one)
};
std::vector<TransferGroup> transfer_groups(const std::vector<TransferLink>& links);

io::ResultTable transfer_table(const std::vector<TransferRow>& rows);
io::ResultTable transfer_group_table(const std::vector<TransferGroup>& groups, const std::vector<TransferLink>& links);
std::string transfer_group_text(const std::vector<TransferGroup>& groups, const std::vector<TransferLink>& links, double alpha,
                                double max_residual);

}  // namespace wam::analysis
