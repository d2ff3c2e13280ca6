#pragma once
// The separability metric on every pair of tasks pooled together (and each task alone, on the
// diagonal), for every (layer, timestep), with summaries over layers and timesteps.
#include <Eigen/Dense>
#include <functional>
#include <string>
#include <vector>

#include "wamsep/metric_sweep.hpp"

namespace wam::analysis {

// How a [layer, timestep] grid of pooled losses becomes one number per task pair.
enum class PairSummary {
  best_layer,  // the minimum over layers of the mean over timesteps
  mean,        // the mean over all layers and timesteps
  best_cell,   // the minimum over (layer, timestep) cells: the default of groups and predict
};
PairSummary parse_pair_summary(const std::string& text);  // throws ParameterError (Parameter::pair_summary)
const char* pair_summary_name(PairSummary summary);

struct PairwiseMatrix {
  std::string model, perturbation;
  std::vector<std::string> tasks;       // K names
  std::vector<int> layers;              // L real indices
  std::vector<double> timesteps;        // T values
  std::vector<double> hinge;            // [K, K, L, T] row-major, symmetric in the task axes
  Eigen::MatrixXd best_layer;           // K x K summary
  Eigen::MatrixXi best_layer_index;     // K x K: the layer index where best_layer is reached
  Eigen::MatrixXd mean;                 // K x K summary
  Eigen::MatrixXd best_cell;            // K x K summary
  Eigen::MatrixXi best_cell_layer;      // K x K: where best_cell is reached
  Eigen::MatrixXd best_cell_timestep;
  Eigen::MatrixXi n_pairs;              // K x K: pairs in the pooled set
  // With a null (has_null): each summary's p-value against the same summary of the K relabelled
  // copies (family-wise over the cells or layers for the best-of summaries); 1 otherwise.
  bool has_null = false;
  Eigen::MatrixXd best_layer_p, mean_p, best_cell_p;
  const Eigen::MatrixXd& summary(PairSummary which) const {
    return which == PairSummary::mean ? mean : which == PairSummary::best_cell ? best_cell : best_layer;
  }
  const Eigen::MatrixXd& summary_p(PairSummary which) const {
    return which == PairSummary::mean ? mean_p : which == PairSummary::best_cell ? best_cell_p : best_layer_p;
  }
};

struct PairwiseRun {
  std::vector<TaskSet> sets;  // singletons first, then pairs (a < b), per group
  SweepResults results;
  std::vector<PairwiseMatrix> matrices;  // one per task group (model, perturbation)
};

// `context`: as run_metric_sweep's (progress in cells of every set).
PairwiseRun run_pairwise(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups, const MetricOptions& options,
                         const RunContext& context);
// The same in this process alone: RunContext{threads, progress}.
PairwiseRun run_pairwise(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups, const MetricOptions& options,
                         int threads, const std::function<void(std::int64_t, std::int64_t)>& progress = {});

}  // namespace wam::analysis
