#include "analysis/basis_file.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <stdexcept>

#include "analysis/result_file_checks.hpp"
#include "io/basis_format.hpp"
#include "io/printable_text.hpp"
#include "wamsep/wa_lqr.hpp"

namespace wam::analysis {

namespace names = io::basis_format::names;

namespace {

std::vector<double> values_of(const Eigen::VectorXd& vector) { return {vector.data(), vector.data() + vector.size()}; }

void add_basis(io::Hdf5Document& document, const std::string& group, const BasisJob& job, const SubspaceBasis& basis) {
  const pca::RowMajorMatrixXf V = basis.V.cast<float>();
  document.group(group);
  document.dataset(group, names::V, {static_cast<std::uint64_t>(V.rows()), static_cast<std::uint64_t>(V.cols())},
                   std::vector<float>(V.data(), V.data() + V.size()),
                   "the basis: D x k, orthonormal columns, the top right singular vectors of the contrast rows d "
                   "(columns past 'rank' are arbitrary)");
  const auto vector = [&](const char* name, const Eigen::VectorXd& values, const char* description) {
    document.dataset(group, name, {static_cast<std::uint64_t>(values.size())}, values_of(values), description);
  };
  vector(names::singular_values, basis.singular_values, "singular values sigma_1 >= ... >= sigma_k of the contrast rows");
  vector(names::explained_variance_cumulative, basis.explained_variance_cumulative,
         "cumulative sum_{j<=i} sigma_j^2 / ||A||_F^2 of the rows A (uncentred)");
  vector(names::ez, basis.ez, "e^z: mean over the rows of V' d (= V' actadd), k");
  vector(names::vz, basis.vz, "v^z = ez / |ez|, k (0 where |ez| = 0)");
  document.dataset(group, names::ez_norm, {}, std::vector<double>{basis.ez_norm}, "|ez|");
  vector(names::actadd, basis.actadd, "the ActAdd vector: mean of the contrast rows d, D");
  document.dataset(group, names::n_rows, {}, std::vector<std::int64_t>{basis.n_rows}, "contrast rows d behind the basis");
  document.dataset(group, names::rank, {}, std::vector<std::int64_t>{static_cast<std::int64_t>(basis.rank)},
                   "numerical rank of the rows, at most k: singular values above rank_tolerance x sigma_1");
  document.dataset(group, names::layers, {job.layers.size()}, std::vector<std::int64_t>(job.layers.begin(), job.layers.end()),
                   "the layers whose rows are stacked (one, or a layer group)");
  document.dataset(group, names::tasks, {job.tasks.size()}, job.tasks, "the tasks whose rows are stacked (one, or every task pooled)");
  document.attribute(group, names::model, job.model);
  document.attribute(group, names::perturbation, job.perturbation);
  document.attribute(group, names::task, job.task_label);
  document.attribute(group, names::layer_group, job.layer_label);
  document.attribute(group, names::timestep, job.timestep);
  document.attribute(group, names::total_squared_norm, basis.total_squared_norm);
  document.attribute(group, names::passes, std::int64_t{basis.passes});
  document.attribute(group, names::block_rows, std::int64_t{basis.block_rows});
  document.attribute(group, names::row_source, basis.row_source);
}

void add_index(io::Hdf5Document& document, const std::vector<BasisJob>& jobs, const std::vector<SubspaceBasis>& bases,
               const std::vector<std::string>& paths) {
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
  const std::string index = root_object(names::index);
  const std::vector<std::uint64_t> shape{jobs.size()};
  document.group(index);
  document.dataset(index, names::index_model, shape, std::move(model), "the model of each basis");
  document.dataset(index, names::index_perturbation, shape, std::move(perturbation), "the perturbation of each basis");
  document.dataset(index, names::index_task, shape, std::move(task),
                   "the task of each basis, a label ('+'-joined when pooled: the names are the basis' own 'tasks' dataset)");
  document.dataset(index, names::index_layer_group, shape, std::move(layers), "the layer or layer group of each basis, a label ('12', '0-9')");
  document.dataset(index, names::index_timestep, shape, std::move(timestep), "the timestep of each basis");
  document.dataset(index, names::index_n_rows, shape, std::move(n_rows), "contrast rows behind each basis");
  document.dataset(index, names::index_rank, shape, std::move(rank), "numerical rank of each basis' rows");
  document.dataset(index, names::index_ez_norm, shape, std::move(ez_norm), "|ez| of each basis");
  document.dataset(index, names::index_path, shape, paths, "the group holding each basis");
}

}  // namespace

io::Hdf5Document basis_document(const std::vector<BasisJob>& jobs, const std::vector<SubspaceBasis>& bases,
                                const io::Metadata& metadata) {
  if (jobs.size() != bases.size()) throw std::logic_error("basis_document: one basis per job expected");
  io::Hdf5Document document;
  for (const auto& [key, value] : metadata) document.attribute("/", key, value);
  const int width = std::max<int>(4, static_cast<int>(std::to_string(jobs.size()).size()));
  std::vector<std::string> paths;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    paths.push_back(fmt::format("/{}/{:0{}}", names::bases, i, width));
    add_basis(document, paths.back(), jobs[i], bases[i]);
  }
  add_index(document, jobs, bases, paths);
  return document;
}

StageQuery stage_query(const LatentDynamics& stages) {
  StageQuery query;
  query.model = stages.model;
  query.perturbation = stages.perturbation;
  query.task = stages.task;
  query.layers = stages.layers;
  query.timesteps = stages.timesteps;
  query.k = stages.dz > 0 ? stages.dz : -1;
  query.k_source = fmt::format("the d_z of {}", stages.path);
  query.stage_source = fmt::format("a stage of {}", stages.path);
  return query;
}

namespace {

// /index of a basis file: the bases that match the query's model, perturbation and task, with their layers.
struct BasisIndex {
  std::vector<std::string> paths, layer_groups;
  std::vector<double> timesteps;
  struct Candidate {
    std::size_t index;
    std::vector<int> layers;
  };
  std::vector<Candidate> candidates;
};

std::string index_object(const char* name) { return fmt::format("/{}/{}", names::index, name); }

BasisIndex read_index(const io::Hdf5Reader& file, const StageQuery& query) {
  const std::string& path = file.path();
  BasisIndex index;
  index.paths = file.strings(index_object(names::index_path));
  const auto perturbations = file.strings(index_object(names::index_perturbation));
  const auto tasks = file.strings(index_object(names::index_task));
  index.layer_groups = file.strings(index_object(names::index_layer_group));
  index.timesteps = file.numbers(index_object(names::index_timestep)).values;
  const std::size_t n = index.paths.size();
  const std::string group = root_object(names::index);
  if (perturbations.size() != n || tasks.size() != n || index.timesteps.size() != n || index.layer_groups.size() != n)
    throw file_error(path, group, "its datasets differ in length");
  const auto models = query.model.empty() ? std::vector<std::string>{} : file.strings(index_object(names::index_model));
  if (!query.model.empty() && models.size() != n) throw file_error(path, group, "its datasets differ in length");
  for (std::size_t i = 0; i < n; ++i) {
    if (!query.model.empty() && models[i] != query.model) continue;
    if (!query.perturbation.empty() && perturbations[i] != query.perturbation) continue;
    if (!query.task.empty() && tasks[i] != query.task) continue;
    const std::string layers = index.paths[i] + "/" + names::layers;
    index.candidates.push_back({i, layer_indices(file.numbers(layers), path, layers, 1, "one or more layer indices")});
  }
  return index;
}

// The one candidate of the index at the query's timestep t and layer; InputError when none or several.
std::size_t find_stage(const BasisIndex& index, const std::string& path, const StageQuery& query, std::size_t t, int layer) {
  std::vector<std::size_t> found;
  for (const auto& c : index.candidates)
    if (same_timestep(index.timesteps[c.index], query.timesteps[t]) && std::find(c.layers.begin(), c.layers.end(), layer) != c.layers.end())
      found.push_back(c.index);
  if (found.size() == 1) return found.front();
  const std::string selection = fmt::format("{}perturbation '{}', task '{}'", query.model.empty() ? "" : fmt::format("model '{}', ", query.model),
                                            query.perturbation.empty() ? "any" : query.perturbation, query.task.empty() ? "any" : query.task);
  const std::string stage = fmt::format("{}, layer {}, timestep {}", selection, layer, io::format_number(query.timesteps[t]));
  const std::string group = root_object(names::index);
  if (found.empty()) throw file_error(path, group, fmt::format("no basis for {} ({})", stage, query.stage_source));
  throw file_error(path, group, fmt::format("{} bases match {} ({} and {}): choose the perturbation and task", found.size(), stage,
                                            index.paths[found[0]], index.paths[found[1]]));
}

// The k every basis must have: the query's, or the first basis read's (k < 0 until then).
struct ExpectedK {
  Eigen::Index k;
  std::string source;
};

// v^z (of the expected k, finite, a unit vector or zero with |e^z| = 0) and |e^z|.
void read_direction(const io::Hdf5Reader& file, StageBasis& basis, ExpectedK& expected) {
  const std::string& path = file.path();
  const std::string vz_object = basis.path + "/" + names::vz;
  const auto vz = file.numbers(vz_object);
  if (expected.k < 0 && vz.shape.size() == 1) expected = {static_cast<Eigen::Index>(vz.shape[0]), fmt::format("the k of {}", basis.path)};
  if (vz.shape.size() != 1 || static_cast<Eigen::Index>(vz.shape[0]) != expected.k)
    throw file_error(path, vz_object, fmt::format("is {}; {} is {} (a basis of another k?)", shape_text(vz.shape),
                                                  expected.source.empty() ? "the expected d_z" : expected.source, expected.k));
  check_finite(vz, path, vz_object);
  basis.vz = Eigen::Map<const Eigen::VectorXd>(vz.values.data(), expected.k);
  const std::string norm_object = basis.path + "/" + names::ez_norm;
  const auto ez_norm = file.numbers(norm_object);
  if (!(ez_norm.shape.empty() || (ez_norm.shape.size() == 1 && ez_norm.shape[0] == 1)) || ez_norm.values.size() != 1)
    throw file_error(path, norm_object, fmt::format("is {}; expected one number, |e^z|", shape_text(ez_norm.shape)));
  basis.ez_norm = ez_norm.values.front();
  if (!(basis.ez_norm >= 0 && basis.ez_norm <= kMaxLatentValue))
    throw file_error(path, norm_object, fmt::format("is {:g}; expected |e^z|, a finite number from 0 to {:g}", basis.ez_norm, kMaxLatentValue));
  // v^z = e^z / |e^z|: a unit vector, or zero where |e^z| = 0 (subspace_basis.hpp).
  const double vz_norm = basis.vz.norm();
  if (basis.ez_norm > 0 ? std::abs(vz_norm - 1.0) > 1e-6 : vz_norm != 0.0)
    throw file_error(path, vz_object, fmt::format("has norm {:g}; expected v^z = e^z / |e^z|, a unit vector ({} with ez_norm {:g})", vz_norm,
                                                  basis.ez_norm > 0 ? "norm 1" : "zero", basis.ez_norm));
}

// V: D x k (D the query's where given), finite, orthonormal columns.
void read_V(const io::Hdf5Reader& file, StageBasis& basis, Eigen::Index k, Eigen::Index dim) {
  const std::string& path = file.path();
  const std::string object = basis.path + "/" + names::V;
  const auto V = file.numbers(object);
  if (V.shape.size() != 2 || static_cast<Eigen::Index>(V.shape[1]) != k || static_cast<Eigen::Index>(V.shape[0]) < k ||
      (dim >= 0 && static_cast<Eigen::Index>(V.shape[0]) != dim))
    throw file_error(path, object, fmt::format("is {}; expected D x k = {} x {} (k <= D)", shape_text(V.shape), dim >= 0 ? std::to_string(dim) : "D", k));
  check_finite(V, path, object);
  basis.V = matrix_at(V.values, 0, static_cast<Eigen::Index>(V.shape[0]), k);
  // Orthonormal columns (float32: to ~1e-7; the coordinates z = V'x and the lifted overlaps assume it).
  const double off = (basis.V.transpose() * basis.V - Eigen::MatrixXd::Identity(k, k)).cwiseAbs().maxCoeff();
  if (!(off <= 1e-3))
    throw file_error(path, object, fmt::format("has columns that are not orthonormal (|V'V - I| up to {:.3g}); expected a basis' orthonormal V", off));
}

}  // namespace

std::vector<std::vector<StageBasis>> read_stage_bases(const std::string& path, const StageQuery& query) {
  const io::Hdf5Reader file(path, "a basis file (wam-separability basis)");
  if (file.string_attribute("/", names::command) != io::basis_format::command_value)
    throw file_error(path, "/", fmt::format("attribute '{}' is not '{}': not a wam-separability basis output", names::command,
                                            io::basis_format::command_value));
  check_complete(file, true, "basis output");
  const BasisIndex index = read_index(file, query);
  ExpectedK expected{query.k, query.k_source};
  std::vector<std::vector<StageBasis>> bases(query.timesteps.size());
  for (std::size_t t = 0; t < query.timesteps.size(); ++t)
    for (const int layer : query.layers) {
      const std::size_t found = find_stage(index, path, query, t, layer);
      StageBasis basis;
      basis.path = index.paths[found];
      basis.layer_group = index.layer_groups[found];
      read_direction(file, basis, expected);
      if (query.with_V) read_V(file, basis, expected.k, query.dim);
      bases[t].push_back(std::move(basis));
    }
  return bases;
}

}  // namespace wam::analysis
