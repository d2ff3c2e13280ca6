#include "wamsep/subspace_basis.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "analysis/axis_selection.hpp"
#include "analysis/contrast_rows.hpp"
#include "io/printable_text.hpp"
#include "io/result_table.hpp"
#include "wamsep/error.hpp"

namespace wam::analysis {

std::vector<ContrastSlab> BasisJob::slabs() const {
  std::vector<ContrastSlab> slabs;
  for (std::size_t entry : entries)
    for (int layer_position : layer_positions) slabs.push_back({entry, layer_position, timestep_position});
  return slabs;
}

namespace {

std::string layers_label(const std::vector<int>& layers) {
  if (layers.size() == 1) return std::to_string(layers.front());
  bool consecutive = true;
  for (std::size_t i = 1; i < layers.size(); ++i) consecutive = consecutive && layers[i] == layers[i - 1] + 1;
  return consecutive ? fmt::format("{}-{}", layers.front(), layers.back()) : fmt::format("{}", fmt::join(layers, "+"));
}

struct LayerUnit {
  std::vector<int> positions, layers;
};

std::vector<LayerUnit> layer_units(const io::FileInfo& file, const TaskGroup& group,
                                   const std::vector<std::vector<IndexRange>>& layer_groups) {
  std::vector<LayerUnit> units;
  if (layer_groups.empty()) {
    for (int position : group.layer_positions) units.push_back({{position}, {file.layers.at(position)}});
    return units;
  }
  for (const auto& wanted : layer_groups) {
    if (wanted.empty()) throw ParameterError(Parameter::basis_layer_groups, "a layer group is empty");
    LayerUnit unit{layer_positions(file.layers, wanted, Parameter::basis_layer_groups, file.path), {}};
    for (int position : unit.positions) unit.layers.push_back(file.layers.at(static_cast<std::size_t>(position)));
    units.push_back(std::move(unit));
  }
  return units;
}

}  // namespace

void check_basis_options(const BasisOptions& options) {
  const auto& svd = options.svd;
  if (svd.k < 1 || svd.k > kMaxBasisRank)
    throw ParameterError(Parameter::basis_k, fmt::format("expected 1 to {}, got {}", kMaxBasisRank, svd.k));
  if (svd.oversampling < 0 || svd.oversampling > kMaxOversampling)
    throw ParameterError(Parameter::basis_oversampling, fmt::format("expected 0 to {}, got {}", kMaxOversampling, svd.oversampling));
  if (svd.power_iterations < -1 || svd.power_iterations > kMaxPowerIterations)
    throw ParameterError(Parameter::basis_power_iterations,
                         fmt::format("expected 0 to {} (or -1 for the default), got {}", kMaxPowerIterations, svd.power_iterations));
  if (svd.threads < 1 || svd.threads > kMaxThreads)
    throw ParameterError(Parameter::basis_threads, fmt::format("expected 1 to {}, got {}", kMaxThreads, svd.threads));
  if (options.memory_bytes < 1) throw ParameterError(Parameter::basis_memory_bytes, "expected at least 1 byte, got 0");
}

std::vector<BasisJob> plan_basis_jobs(const io::DumpSet& dumps, const std::vector<TaskGroup>& groups,
                                      const std::vector<std::vector<IndexRange>>& layer_groups, bool pool_tasks) {
  std::vector<BasisJob> jobs;
  for (const auto& group : groups) {
    if (group.entries.empty()) continue;
    const auto& file = dumps.file_of(dumps.entries()[group.entries.front()]);
    std::vector<std::vector<std::size_t>> task_sets;
    if (pool_tasks) task_sets.push_back(group.entries);
    else
      for (std::size_t entry : group.entries) task_sets.push_back({entry});
    for (const auto& entries : task_sets) {
      std::vector<std::string> names;
      for (std::size_t entry : entries) names.push_back(dumps.entries()[entry].task);
      for (const auto& unit : layer_units(file, group, layer_groups))
        for (int timestep_position : group.timestep_positions)
          jobs.push_back({group.model, group.perturbation, entries, unit.positions, timestep_position,
                          fmt::format("{}", fmt::join(names, "+")), layers_label(unit.layers), unit.layers,
                          file.timesteps.at(timestep_position), names});
    }
  }
  return jobs;
}

Eigen::Index numerical_rank(const Eigen::VectorXd& singular_values, std::int64_t n_rows) {
  if (singular_values.size() == 0 || !(singular_values[0] > 0)) return 0;
  const double threshold = kRankTolerance * singular_values[0];
  Eigen::Index rank = 0;
  while (rank < singular_values.size() && singular_values[rank] > threshold) ++rank;
  return std::min<Eigen::Index>(rank, n_rows);
}

SubspaceBasis describe_basis(const pca::RandomizedSvdResult& svd, const Eigen::VectorXd& mean_row) {
  SubspaceBasis basis;
  basis.V = svd.V;
  basis.singular_values = svd.singular_values;
  basis.total_squared_norm = svd.total_squared_norm;
  basis.n_rows = svd.rows;
  basis.passes = svd.passes;
  basis.rank = numerical_rank(svd.singular_values, svd.rows);
  const Eigen::Index k = svd.singular_values.size();
  basis.explained_variance_cumulative.resize(k);
  double captured = 0.0;
  for (Eigen::Index i = 0; i < k; ++i) {
    captured += svd.singular_values[i] * svd.singular_values[i];
    basis.explained_variance_cumulative[i] = svd.total_squared_norm > 0 ? captured / svd.total_squared_norm : 0.0;
  }
  basis.actadd = mean_row;
  basis.ez = svd.V.transpose() * mean_row;  // the mean of P d is P times the mean of d
  basis.ez_norm = basis.ez.norm();
  basis.vz = basis.ez_norm > 0 ? Eigen::VectorXd(basis.ez / basis.ez_norm) : Eigen::VectorXd::Zero(k);
  // Never a non-finite basis (the float32 products are scaled, pca/gram_operator_pass.cpp; this
  // is the guard that a result file never holds one marked complete).
  if (!basis.V.allFinite() || !basis.singular_values.allFinite() || !basis.explained_variance_cumulative.allFinite() ||
      !basis.ez.allFinite() || !std::isfinite(basis.ez_norm) || !basis.actadd.allFinite() || !std::isfinite(basis.total_squared_norm))
    throw InputError("basis: the SVD of the contrast rows gave a value that is not finite; expected finite activations below 1e38 "
                     "in magnitude");
  return basis;
}

SubspaceBasis compute_subspace_basis(const io::DumpSet& dumps, const BasisJob& job, const BasisOptions& options,
                                     const std::function<void(Eigen::Index)>& progress) {
  check_basis_options(options);
  ContrastRowSource source(dumps, job.slabs(), options.memory_bytes);
  if (progress) source.set_on_block(progress);
  const auto svd = pca::randomized_svd(source, options.svd);
  SubspaceBasis basis;
  try {
    basis = describe_basis(svd, source.mean_row());
  } catch (const InputError& error) {
    const auto& entry = dumps.entries().at(job.entries.front());
    throw InputError(io::printable(fmt::format("{}: model '{}', perturbation '{}', task '{}', layers {}, timestep {}: {}",
                                               dumps.file_of(entry).path, job.model, job.perturbation, job.task_label, job.layer_label,
                                               io::format_number(job.timestep), error.what())));
  }
  basis.row_source = source.any_unpooled() ? (source.any_pooled() ? "rows+pooled" : "rows") : "pooled";
  basis.block_rows = source.block_rows();
  return basis;
}

}  // namespace wam::analysis
