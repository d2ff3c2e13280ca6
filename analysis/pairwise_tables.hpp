#pragma once
// The outputs of a pairwise run, built in one place for the CLI's files and the Python binding's
// dicts: the rows (every set x layer x timestep, sweep_table), the three summary tables, the cases
// table (`predict --cases`' input) and, per model x perturbation, the matrices with their axes.
#include <string>
#include <vector>

#include "wamsep/pairwise.hpp"
#include "io/hdf5_document.hpp"
#include "io/result_table.hpp"

namespace wam::analysis {

// One array of a matrix group (/pairwise/<model>/<perturbation>/ of OUT.h5): its name, shape,
// row-major values, description and axes. in_file false: in the binding's dict only (the argmin
// cells and the pair counts are in OUT_pairs.csv and the tables, not stored twice in OUT.h5).
struct MatrixArray {
  io::Hdf5Document::Dataset dataset;
  bool in_file = true;
};
// In their order in OUT.h5 and in the binding's dict.
std::vector<MatrixArray> pairwise_matrix_arrays(const PairwiseMatrix& matrix);

// OUT.csv (every set x layer x timestep), OUT_best-layer.csv, OUT_mean.csv and OUT_best-cell.csv
// (the matrices, with p-values), OUT_pairs.csv (model, perturbation, source_task, target_task,
// hinge_loss (best cell), p_value, n_pairs, best_layer, best_timestep, summary: the input format of
// `predict --cases`, which groups them as the run did) and OUT.h5's matrices (per model x
// perturbation the [task, task, layer, timestep] array and the summaries with their axes' labels).
// OUT_transfer.csv (every source -> target x layer x timestep: analysis/transfer_tables.hpp) and
// OUT_transfer-groups.csv (the vector-transfer groups, one row per member) with their text.
struct PairwiseTables {
  io::ResultTable rows, best_layer, mean, best_cell, pairs;
  io::Hdf5Document matrices;
  io::ResultTable transfer, transfer_groups;
  std::string transfer_text;
};
PairwiseTables pairwise_tables(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups, double alpha, const PairwiseRun& run);
// One row per (model, perturbation, source task, target task) of every matrix, with the summary's
// pooled loss, p-value, pairs, where the summary is reached and the summary's name.
io::ResultTable pair_cases_table(const std::vector<PairwiseMatrix>& matrices, PairSummary summary);

}  // namespace wam::analysis
