#pragma once
// The separability metric on every pair of tasks pooled together (and each task alone, on the
// diagonal), for every (layer, timestep), with summaries over layers and timesteps.
#include <Eigen/Dense>
#include <functional>
#include <string>
#include <vector>

#include "analysis/metric_sweep.hpp"

namespace wam::analysis {

// How a [layer, timestep] grid of pooled losses becomes one number per task pair.
enum class PairSummary {
  best_layer,  // default: the minimum over layers of the mean over timesteps
  mean,        // the mean over all layers and timesteps
};
PairSummary parse_pair_summary(const std::string& text);  // throws UsageError naming --summary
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
  const Eigen::MatrixXd& summary(PairSummary which) const { return which == PairSummary::mean ? mean : best_layer; }
};

struct PairwiseRun {
  std::vector<TaskSet> sets;  // singletons first, then pairs (a < b), per group
  SweepResults results;
  std::vector<PairwiseMatrix> matrices;  // one per task group (model, perturbation)
};

PairwiseRun run_pairwise(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups, const MetricOptions& options,
                         int threads, const std::function<void(std::int64_t, std::int64_t)>& progress = {});

}  // namespace wam::analysis
