#pragma once
// Rank-k steering subspace bases (SPEC "Subspace basis", paper Sec. 4.2, App. E.2-E.4): per
// (model, perturbation, task or pooled tasks, layer or layer group, timestep), a streaming
// randomized SVD of the stacked contrast rows d = x+ - x- gives V (D x k), P = V'; with it the
// singular values, cumulative explained variance sigma_i^2 / ||A||_F^2 (uncentred), e^z = mean of
// P d = P a, v^z = e^z / |e^z| and the ActAdd vector a = mean of d.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "wamsep/contrast_slab.hpp"
#include "wamsep/metric_sweep.hpp"
#include "wamsep/randomized_svd.hpp"

namespace wam::analysis {

struct BasisOptions {
  pca::RandomizedSvdOptions svd;
  std::uint64_t memory_bytes = kDefaultBasisMemory;  // bounds the contrast-row block buffers
};

// The ranges check_basis_options holds BasisOptions to.
inline constexpr int kMaxBasisRank = 4096;           // svd.k: 1 to 4096 (and at most a dump's D)
inline constexpr int kMaxOversampling = 4096;        // svd.oversampling: 0 to 4096
inline constexpr int kMaxPowerIterations = 100;      // svd.power_iterations: 0 to 100, or -1 (the default)
inline constexpr int kMaxThreads = 256;              // svd.threads: 1 to 256

// liblinear's check_parameter for the bases: throws ParameterError (wamsep/error.hpp) naming the first
// field of `options` out of range (memory_bytes: at least 1). compute_subspace_basis calls it first.
void check_basis_options(const BasisOptions& options);

// One basis to compute: the rows of every (entry, layer position) at one timestep, stacked.
struct BasisJob {
  std::string model, perturbation;
  std::vector<std::size_t> entries;   // one task, or every selected task of the perturbation pooled
  std::vector<int> layer_positions;   // one layer, or a layer group
  int timestep_position = 0;
  std::string task_label;             // "task_3", or "task_0+task_1+..." when pooled
  std::string layer_label;            // "12"; for a group "0-9" (consecutive layers) or "3+7+11"
  std::vector<int> layers;            // real layer indices
  double timestep = 0.0;
  std::vector<std::string> tasks;     // the task names behind task_label, one each
  std::vector<ContrastSlab> slabs() const;
};

// layer_groups: real layer indices and ranges per group (empty: one job per selected layer of each
// group), selected as SweepSelection::layers are: a group {between(0, 9)} on a dump storing layers
// 3, 7, 11 pools layers 3 and 7. Throws ParameterError (Parameter::basis_layer_groups) when a
// single layer is not in a model's /layers, a range holds none of them, or a group is empty.
std::vector<BasisJob> plan_basis_jobs(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                                      const std::vector<std::vector<IndexRange>>& layer_groups, bool pool_tasks);

// The numerical rank of a basis' rows: the number of singular values above kRankTolerance x sigma_1
// (and at most the number of rows). The randomized SVD forms A'A from float32 rows, which leaves the
// singular values of A's null directions at about 1.2e-4 sigma_1 (measured with D = 64 to 2048;
// sqrt(eps_float32) = 3.5e-4): 1e-3 is about 3 sqrt(eps_float32), ~8x above them and far below
// the data's own directions. V's columns past the rank span no direction of the rows: arbitrary.
inline constexpr double kRankTolerance = 1e-3;
Eigen::Index numerical_rank(const Eigen::VectorXd& singular_values, std::int64_t n_rows);

struct SubspaceBasis {
  Eigen::MatrixXd V;                               // D x k, orthonormal
  Eigen::VectorXd singular_values;                 // k, descending
  Eigen::VectorXd explained_variance_cumulative;   // k: sum_{j<=i} sigma_j^2 / ||A||_F^2
  Eigen::VectorXd ez;                              // k: mean over rows of V' d (= V' a)
  Eigen::VectorXd vz;                              // k: ez / |ez| (zero if |ez| = 0)
  double ez_norm = 0.0;
  Eigen::Index rank = 0;                           // numerical_rank: at most k; columns of V past it are arbitrary
  Eigen::VectorXd actadd;                          // D: mean of the rows d
  double total_squared_norm = 0.0;                 // ||A||_F^2
  std::int64_t n_rows = 0;
  int passes = 0;                                  // passes over the rows made by the SVD
  std::string row_source;                          // "rows", "pooled" or "rows+pooled"
  Eigen::Index block_rows = 0;                     // rows per block streamed
};

// The derived quantities from an SVD of the rows and their mean (pure numerics). Throws InputError
// when any of them is not finite (compute_subspace_basis adds the slab to the message).
SubspaceBasis describe_basis(const pca::RandomizedSvdResult& svd, const Eigen::VectorXd& mean_row);

// Streams the job's contrast rows through the randomized SVD. progress(rows visited) per block.
SubspaceBasis compute_subspace_basis(const io::DumpSet& dumps, const BasisJob& job, const BasisOptions& options,
                                     const std::function<void(Eigen::Index)>& progress = {});

// Every job's basis, in the jobs' order: `basis` and the CLI's basis command. In this process each
// job by compute_subspace_basis; with context.split, on the ranks of the job together (every rank
// gets every basis). context.progress(done, total): rows streamed over all passes (the passes of a
// basis are known after the first one). The threads are options.svd.threads (checked with the
// options); context.threads is not used.
std::vector<SubspaceBasis> run_basis_sweep(const io::DumpSet& dumps, const std::vector<BasisJob>& jobs, const BasisOptions& options,
                                           const RunContext& context = {});

}  // namespace wam::analysis
