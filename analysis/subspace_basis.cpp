#include "analysis/subspace_basis.hpp"

#include <algorithm>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "io/atomic_output.hpp"
#include "io/error.hpp"
#include "io/hdf5_write.hpp"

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
                                   const std::vector<std::vector<int>>& layer_groups) {
  std::vector<LayerUnit> units;
  if (layer_groups.empty()) {
    for (int position : group.layer_positions) units.push_back({{position}, {file.layers.at(position)}});
    return units;
  }
  for (const auto& layers : layer_groups) {
    LayerUnit unit{{}, layers};
    for (int layer : layers) {
      const auto it = std::find(file.layers.begin(), file.layers.end(), layer);
      if (it == file.layers.end())
        throw ParameterError(Parameter::basis_layer_groups, fmt::format("layer {} is not in /layers of {} (it holds {})",
                                                                        layer, file.path, fmt::join(file.layers, ", ")));
      unit.positions.push_back(static_cast<int>(it - file.layers.begin()));
    }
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
                                      const std::vector<std::vector<int>>& layer_groups, bool pool_tasks) {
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
                          file.timesteps.at(timestep_position)});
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
  return basis;
}

SubspaceBasis compute_subspace_basis(const io::DumpSet& dumps, const BasisJob& job, const BasisOptions& options,
                                     const std::function<void(Eigen::Index)>& progress) {
  check_basis_options(options);
  ContrastRowSource source(dumps, job.slabs(), options.memory_bytes);
  if (progress) source.set_on_block(progress);
  const auto svd = pca::randomized_svd(source, options.svd);
  SubspaceBasis basis = describe_basis(svd, source.mean_row());
  basis.row_source = source.any_unpooled() ? (source.any_pooled() ? "rows+pooled" : "rows") : "pooled";
  basis.block_rows = source.block_rows();
  return basis;
}

namespace {

void write_scalar(io::Hdf5Target target, const std::string& name, hid_t file_type, hid_t memory_type, const void* value) {
  io::Hdf5Handle space(H5Screate(H5S_SCALAR));
  io::check_hdf5(space.get(), target.file, name, "creating dataspace");
  io::Hdf5Handle plist(H5Pcreate(H5P_DATASET_CREATE));
  io::check_hdf5(plist.get(), target.file, name, "creating property list");
  io::check_hdf5(H5Pset_obj_track_times(plist.get(), 0), target.file, name, "setting property");
  io::Hdf5Handle dataset(H5Dcreate2(target.location, name.c_str(), file_type, space.get(), H5P_DEFAULT, plist.get(), H5P_DEFAULT));
  io::check_hdf5(dataset.get(), target.file, name, "creating dataset");
  io::check_hdf5(H5Dwrite(dataset.get(), memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, value), target.file, name, "writing dataset");
}

void write_vector(io::Hdf5Target target, const std::string& name, const Eigen::VectorXd& values) {
  write_dataset(target, name, {static_cast<std::uint64_t>(values.size())}, values.data());
}

void write_one_basis(io::Hdf5Target group, const BasisJob& job, const SubspaceBasis& basis) {
  const pca::RowMajorMatrixXf V = basis.V.cast<float>();
  write_dataset(group, "V", {static_cast<std::uint64_t>(V.rows()), static_cast<std::uint64_t>(V.cols())}, V.data());
  write_vector(group, "singular_values", basis.singular_values);
  write_vector(group, "explained_variance_cumulative", basis.explained_variance_cumulative);
  write_vector(group, "ez", basis.ez);
  write_vector(group, "vz", basis.vz);
  write_scalar(group, "ez_norm", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &basis.ez_norm);
  write_vector(group, "actadd", basis.actadd);
  write_scalar(group, "n_rows", H5T_STD_I64LE, H5T_NATIVE_INT64, &basis.n_rows);
  const std::int64_t rank = basis.rank;
  write_scalar(group, "rank", H5T_STD_I64LE, H5T_NATIVE_INT64, &rank);
  const std::vector<std::int64_t> layers(job.layers.begin(), job.layers.end());
  write_dataset(group, "layers", {layers.size()}, layers.data());
  write_string_attribute(group, "model", job.model);
  write_string_attribute(group, "perturbation", job.perturbation);
  write_string_attribute(group, "task", job.task_label);
  write_string_attribute(group, "layer_group", job.layer_label);
  write_double_attribute(group, "timestep", job.timestep);
  write_double_attribute(group, "total_squared_norm", basis.total_squared_norm);
  write_integer_attribute(group, "passes", basis.passes);
  write_integer_attribute(group, "block_rows", basis.block_rows);
  write_string_attribute(group, "row_source", basis.row_source);
}

void write_index(io::Hdf5Target root, const std::vector<BasisJob>& jobs, const std::vector<SubspaceBasis>& bases,
                 const std::vector<std::string>& paths) {
  io::Hdf5Handle index = io::create_group(root, "index");
  const io::Hdf5Target target{index.get(), root.file};
  std::vector<std::string> model, perturbation, task, layers;
  std::vector<double> timestep, ez_norm;
  std::vector<std::int64_t> n_rows, rank;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    model.push_back(jobs[i].model);
    perturbation.push_back(jobs[i].perturbation);
    task.push_back(jobs[i].task_label);
    layers.push_back(jobs[i].layer_label);
    timestep.push_back(jobs[i].timestep);
    ez_norm.push_back(bases[i].ez_norm);
    n_rows.push_back(bases[i].n_rows);
    rank.push_back(bases[i].rank);
  }
  write_strings_dataset(target, "model", model);
  write_strings_dataset(target, "perturbation", perturbation);
  write_strings_dataset(target, "task", task);
  write_strings_dataset(target, "layer_group", layers);
  write_dataset(target, "timestep", {timestep.size()}, timestep.data());
  write_dataset(target, "n_rows", {n_rows.size()}, n_rows.data());
  write_dataset(target, "rank", {rank.size()}, rank.data());
  write_dataset(target, "ez_norm", {ez_norm.size()}, ez_norm.data());
  write_strings_dataset(target, "path", paths);
}

}  // namespace

void write_basis_file(const std::string& path, const std::vector<BasisJob>& jobs, const std::vector<SubspaceBasis>& bases,
                      const io::Metadata& metadata) {
  if (jobs.size() != bases.size()) throw std::logic_error("write_basis_file: one basis per job expected");
  io::AtomicOutput output(path);
  std::size_t data_bytes = 0;
  for (const auto& basis : bases) data_bytes += 4 * basis.V.size() + 8 * (2 * basis.V.cols() + basis.actadd.size()) + 4096;
  io::MemoryHdf5File file(output.temporary_path(), data_bytes);
  const io::Hdf5Target root{file.get(), path};
  for (const auto& [key, value] : metadata) write_string_attribute(root, key, value);
  const int width = std::max<int>(4, static_cast<int>(std::to_string(jobs.size()).size()));
  std::vector<std::string> paths;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    paths.push_back(fmt::format("/bases/{:0{}}", i, width));
    io::Hdf5Handle group = io::create_group(root, paths.back());
    write_one_basis({group.get(), path}, jobs[i], bases[i]);
  }
  write_index(root, jobs, bases, paths);
  // Written last: a reader that finds it knows every other object is complete.
  write_string_attribute(root, "complete", "yes");
  const auto image = file.image();
  io::write_temporary(output, std::string_view(image.data(), image.size()));
  output.commit();
}

}  // namespace wam::analysis
