#include "analysis/basis_file.hpp"

#include <fmt/format.h>
#include <stdexcept>

namespace wam::analysis {

namespace {

std::vector<double> values_of(const Eigen::VectorXd& vector) { return {vector.data(), vector.data() + vector.size()}; }

void add_basis(io::Hdf5Document& document, const std::string& group, const BasisJob& job, const SubspaceBasis& basis) {
  const pca::RowMajorMatrixXf V = basis.V.cast<float>();
  document.group(group);
  document.dataset(group, "V", {static_cast<std::uint64_t>(V.rows()), static_cast<std::uint64_t>(V.cols())},
                   std::vector<float>(V.data(), V.data() + V.size()),
                   "the basis: D x k, orthonormal columns, the top right singular vectors of the contrast rows d "
                   "(columns past 'rank' are arbitrary)");
  const auto vector = [&](const char* name, const Eigen::VectorXd& values, const char* description) {
    document.dataset(group, name, {static_cast<std::uint64_t>(values.size())}, values_of(values), description);
  };
  vector("singular_values", basis.singular_values, "singular values sigma_1 >= ... >= sigma_k of the contrast rows");
  vector("explained_variance_cumulative", basis.explained_variance_cumulative,
         "cumulative sum_{j<=i} sigma_j^2 / ||A||_F^2 of the rows A (uncentred)");
  vector("ez", basis.ez, "e^z: mean over the rows of V' d (= V' actadd), k");
  vector("vz", basis.vz, "v^z = ez / |ez|, k (0 where |ez| = 0)");
  document.dataset(group, "ez_norm", {}, std::vector<double>{basis.ez_norm}, "|ez|");
  vector("actadd", basis.actadd, "the ActAdd vector: mean of the contrast rows d, D");
  document.dataset(group, "n_rows", {}, std::vector<std::int64_t>{basis.n_rows}, "contrast rows d behind the basis");
  document.dataset(group, "rank", {}, std::vector<std::int64_t>{static_cast<std::int64_t>(basis.rank)},
                   "numerical rank of the rows, at most k: singular values above rank_tolerance x sigma_1");
  document.dataset(group, "layers", {job.layers.size()}, std::vector<std::int64_t>(job.layers.begin(), job.layers.end()),
                   "the layers whose rows are stacked (one, or a layer group)");
  document.dataset(group, "tasks", {job.tasks.size()}, job.tasks, "the tasks whose rows are stacked (one, or every task pooled)");
  document.attribute(group, "model", job.model);
  document.attribute(group, "perturbation", job.perturbation);
  document.attribute(group, "task", job.task_label);
  document.attribute(group, "layer_group", job.layer_label);
  document.attribute(group, "timestep", job.timestep);
  document.attribute(group, "total_squared_norm", basis.total_squared_norm);
  document.attribute(group, "passes", std::int64_t{basis.passes});
  document.attribute(group, "block_rows", std::int64_t{basis.block_rows});
  document.attribute(group, "row_source", basis.row_source);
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
  const std::string index = "/index";
  const std::vector<std::uint64_t> shape{jobs.size()};
  document.group(index);
  document.dataset(index, "model", shape, std::move(model), "the model of each basis");
  document.dataset(index, "perturbation", shape, std::move(perturbation), "the perturbation of each basis");
  document.dataset(index, "task", shape, std::move(task),
                   "the task of each basis, a label ('+'-joined when pooled: the names are the basis' own 'tasks' dataset)");
  document.dataset(index, "layer_group", shape, std::move(layers), "the layer or layer group of each basis, a label ('12', '0-9')");
  document.dataset(index, "timestep", shape, std::move(timestep), "the timestep of each basis");
  document.dataset(index, "n_rows", shape, std::move(n_rows), "contrast rows behind each basis");
  document.dataset(index, "rank", shape, std::move(rank), "numerical rank of each basis' rows");
  document.dataset(index, "ez_norm", shape, std::move(ez_norm), "|ez| of each basis");
  document.dataset(index, "path", shape, paths, "the group holding each basis");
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
    paths.push_back(fmt::format("/bases/{:0{}}", i, width));
    add_basis(document, paths.back(), jobs[i], bases[i]);
  }
  add_index(document, jobs, bases, paths);
  return document;
}

}  // namespace wam::analysis
