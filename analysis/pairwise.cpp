#include "wamsep/pairwise.hpp"

#include <fmt/format.h>
#include <limits>

#include "analysis/sweep_table.hpp"
#include "wamsep/error.hpp"

namespace wam::analysis {

PairSummary parse_pair_summary(const std::string& text) {
  if (text == "best-layer") return PairSummary::best_layer;
  if (text == "mean") return PairSummary::mean;
  if (text == "best-cell") return PairSummary::best_cell;
  throw ParameterError(Parameter::pair_summary,
                       fmt::format("'{}' is not a summary; expected best-cell, best-layer or mean", text));
}

const char* pair_summary_name(PairSummary summary) {
  switch (summary) {
    case PairSummary::best_layer: return "best-layer";
    case PairSummary::mean: return "mean";
    case PairSummary::best_cell: return "best-cell";
  }
  return "?";
}

PairwiseRun run_pairwise(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups, const MetricOptions& options,
                         int threads, const std::function<void(std::int64_t, std::int64_t)>& progress) {
  return run_pairwise(dumps, groups, options, RunContext{threads, progress, nullptr});
}

namespace {

// The sets of every group: each task alone, then each pair (a < b). set_of[g](i, j): the index of
// the set pooling tasks i and j of group g (the singleton when i == j).
std::vector<TaskSet> pairwise_sets(const std::vector<TaskGroup>& groups, std::vector<Eigen::MatrixXi>& set_of) {
  std::vector<TaskSet> sets;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const auto K = static_cast<int>(groups[g].entries.size());
    Eigen::MatrixXi index(K, K);
    for (int i = 0; i < K; ++i) {
      index(i, i) = static_cast<int>(sets.size());
      sets.push_back({g, {groups[g].entries[i]}});
    }
    for (int i = 0; i < K; ++i)
      for (int j = i + 1; j < K; ++j) {
        index(i, j) = index(j, i) = static_cast<int>(sets.size());
        sets.push_back({g, {groups[g].entries[i], groups[g].entries[j]}});
      }
    set_of.push_back(index);
  }
  return sets;
}

// A group's matrix with its axes and every array sized (p-values 1 until a null sets them).
PairwiseMatrix empty_matrix(const io::DumpSet& dumps, const TaskGroup& group) {
  const auto& file = dumps.file_of(dumps.entries()[group.entries.front()]);
  PairwiseMatrix m;
  m.model = group.model;
  m.perturbation = group.perturbation;
  for (std::size_t e : group.entries) m.tasks.push_back(dumps.entries()[e].task);
  for (int l : group.layer_positions) m.layers.push_back(file.layers[l]);
  for (int t : group.timestep_positions) m.timesteps.push_back(file.timesteps[t]);
  const auto K = static_cast<int>(m.tasks.size());
  m.hinge.resize(static_cast<std::size_t>(K * K) * m.layers.size() * m.timesteps.size());
  m.best_layer.resize(K, K);
  m.best_layer_index.resize(K, K);
  m.mean.resize(K, K);
  m.best_cell.resize(K, K);
  m.best_cell_layer.resize(K, K);
  m.best_cell_timestep.resize(K, K);
  m.n_pairs.resize(K, K);
  m.best_layer_p.setOnes(K, K);
  m.mean_p.setOnes(K, K);
  m.best_cell_p.setOnes(K, K);
  return m;
}

// Cell (i, j) of a matrix from its set's cells and summary.
void fill_pair(PairwiseMatrix& m, int i, int j, const std::vector<MetricResult>& cells, const SetSummary& summary) {
  const auto K = static_cast<std::size_t>(m.tasks.size());
  const auto L = m.layers.size(), T = m.timesteps.size();
  double total = 0;
  for (std::size_t l = 0; l < L; ++l) {
    double layer_sum = 0;
    for (std::size_t t = 0; t < T; ++t) {
      const double h = cells[l * T + t].svm.mean_hinge;
      m.hinge[((static_cast<std::size_t>(i) * K + static_cast<std::size_t>(j)) * L + l) * T + t] = h;
      layer_sum += h;
    }
    total += layer_sum;
  }
  m.mean(i, j) = total / static_cast<double>(L * T);
  // The best-layer and best-cell summaries are the set's summary (summarize_sets).
  m.best_layer(i, j) = summary.best_block;
  m.best_layer_index(i, j) = summary.best_block_layer;
  m.best_cell(i, j) = summary.best;
  m.best_cell_layer(i, j) = summary.best_layer;
  m.best_cell_timestep(i, j) = summary.best_timestep;
  m.n_pairs(i, j) = static_cast<int>(cells.front().n_pairs);
  m.has_null = summary.has_null;
  if (summary.has_null) {
    m.best_layer_p(i, j) = summary.best_block_p_fwe;
    m.mean_p(i, j) = summary.mean_p;
    m.best_cell_p(i, j) = summary.best_p_fwe;
  }
}

}  // namespace

PairwiseRun run_pairwise(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups, const MetricOptions& options,
                         const RunContext& context) {
  PairwiseRun run;
  std::vector<Eigen::MatrixXi> set_of;
  run.sets = pairwise_sets(groups, set_of);
  run.results = run_metric_sweep(dumps, groups, run.sets, options, context);
  const std::vector<SetSummary> summaries = summarize_sets(dumps, groups, run.sets, run.results);
  for (std::size_t g = 0; g < groups.size(); ++g) {
    PairwiseMatrix m = empty_matrix(dumps, groups[g]);
    const auto K = static_cast<int>(m.tasks.size());
    for (int i = 0; i < K; ++i)
      for (int j = 0; j < K; ++j) {
        const auto set = static_cast<std::size_t>(set_of[g](i, j));
        fill_pair(m, i, j, run.results.results[set], summaries[set]);
      }
    run.matrices.push_back(std::move(m));
  }
  return run;
}

}  // namespace wam::analysis
