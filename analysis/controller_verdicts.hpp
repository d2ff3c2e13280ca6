#pragma once
// Verdicts per controller (docs/method.md, "Verdicts per controller"): per target task of a
// pairwise run, one verdict for an open-loop shift (ActAdd, x += gamma m: needs a consistent,
// significant mean contrast of its own, or a source's vector that transfers to it with a small
// residual) and one for the subspace / WA-LQR route (needs a significant contrast that a basis of
// few directions holds: explained variance at the chosen k), each with its reason, and the advice
// that follows from them (where and how strongly to steer). Activation-only: whether a steer
// reaches the actions needs the model (the package's replay), which these verdicts do not see.
#include <string>
#include <vector>

#include "analysis/reach_verdicts.hpp"
#include "analysis/transfer_tables.hpp"
#include "wamsep/pairwise.hpp"
#include "io/result_table.hpp"

namespace wam::analysis {

struct VerdictOptions {
  double alpha = 0.05;             // Benjamini-Hochberg level over every single-task row of the run
  double min_consistency = 0.5;    // ActAdd: contrast_consistency at the cell (noise: ~1/N)
  double max_residual = kDefaultTransferResidual;  // a source's vector serves a target
  double min_explained = 0.9;      // subspace: the share of the contrasts' energy the basis must hold
};
// Throws ParameterError-free std::invalid_argument naming the field out of range (the CLI checks first).
void check_verdict_options(const VerdictOptions& options);

// The statistics of one (task, layer, timestep) cell used by the verdicts.
struct VerdictCell {
  int layer = 0;
  double timestep = 0;
  double hinge = 1, hinge_q = 1;  // the paper's metric and its q-value (1 without a null)
  double consistency = 0, effect_size = 0, effect_q = 1 /* q of the consistency */, shift_to_spread = 0, norm = 0;
  int k = 0;                       // the smallest k whose explained variance reaches min_explained (0: none within the row's)
  double explained_at_k = 0;       // at k, or at the row's components where none reaches it
  int components = 0;
};

struct ControllerVerdict {
  std::string model, perturbation, task;
  // ActAdd, from the task's own contrast.
  bool actadd = false;
  std::string actadd_verdict, actadd_reason;
  VerdictCell actadd_cell;          // the best cell (largest consistency among the significant ones)
  std::vector<VerdictCell> actadd_cells;  // every cell that passes, in layer, timestep order
  // ActAdd from another task's vector (the best source of the vector-transfer links).
  bool transfer = false;
  std::string transfer_source, transfer_reason;
  double transfer_residual = 1, transfer_gamma = 0, transfer_residual_unit = 1;
  int transfer_layer = 0;
  double transfer_timestep = 0;
  // The subspace / WA-LQR route.
  bool subspace = false;
  std::string subspace_verdict, subspace_reason;
  VerdictCell subspace_cell;
  // Cells where the hinge or the contrast beats chance (what carries the perturbation).
  std::vector<VerdictCell> significant_cells;
  // The activation-only ActAdd verdicts (own, by transfer): actadd and transfer before join_reach.
  bool actadd_activation = false, transfer_activation = false;
  // The steers replayed on the model that join_reach used (own vector; the transfer source's).
  bool actadd_reach_known = false, transfer_reach_known = false;
  ReachMeasure actadd_reach, transfer_reach;
};

std::vector<ControllerVerdict> controller_verdicts(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                                                   const PairwiseRun& run, const std::vector<TransferLink>& links,
                                                   const VerdictOptions& options);

// Joins measured reach to the verdicts (analysis/reach_verdicts.hpp): where the task's own steer (at
// the ActAdd cell's layer when measured there) or its transfer source's was replayed, that ActAdd
// verdict also needs test_reach to pass, and its reason says what the replay found.
void join_reach(std::vector<ControllerVerdict>& verdicts, const std::vector<ReachMeasure>& measures, const ReachOptions& options);

// One row per target task: both verdicts, their reasons and cells (OUT_verdicts.csv).
io::ResultTable verdict_table(const std::vector<ControllerVerdict>& verdicts);

// Advice a user can follow as written (docs/method.md, "Advice"): per steerable target, the layer
// and timesteps, the strength, the basis rank k, the transfer residual of each group member and the
// shift on clean inputs; where nothing is steerable, where the perturbation is carried and what
// would settle it. `markdown`: a Markdown list.
std::string advice_text(const std::vector<ControllerVerdict>& verdicts, const std::vector<TransferGroup>& transfer_groups,
                        const std::vector<TransferLink>& links, const VerdictOptions& options);

}  // namespace wam::analysis
