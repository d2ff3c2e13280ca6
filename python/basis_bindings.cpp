// wamsep.basis (contrast rows from arrays) and wamsep.basis_sweep (the CLI's basis command over
// dumps): rank-k steering subspace bases by the library's streaming randomized SVD.
#include <fmt/format.h>
#include <set>

#include "binding.hpp"

namespace wamsep {
namespace {

analysis::BasisOptions basis_options(int k, int oversampling, int power_iterations, std::uint64_t seed, int threads,
                                     std::uint64_t memory) {
  analysis::BasisOptions options;
  options.svd.k = k;
  options.svd.oversampling = oversampling;
  options.svd.power_iterations = power_iterations;
  options.svd.seed = seed;
  options.svd.threads = threads;
  options.memory_bytes = memory;
  analysis::check_basis_options(options);
  return options;
}

void require_k_within(int k, std::int64_t dim, const std::string& where) {
  if (k > dim) throw py::value_error(fmt::format("k: {} is more than the width D = {} of {}", k, dim, where));
}

py::dict basis_dict(const analysis::SubspaceBasis& basis) {
  py::dict out;
  out["V"] = numpy_matrix(basis.V);
  out["singular_values"] = numpy_vector(basis.singular_values);
  out["explained_variance_cumulative"] = numpy_vector(basis.explained_variance_cumulative);
  out["ez"] = numpy_vector(basis.ez);
  out["vz"] = numpy_vector(basis.vz);
  out["ez_norm"] = basis.ez_norm;
  out["actadd"] = numpy_vector(basis.actadd);
  out["n_rows"] = basis.n_rows;
  out["rank"] = static_cast<std::int64_t>(basis.rank);
  out["total_squared_norm"] = basis.total_squared_norm;
  out["passes"] = basis.passes;
  out["block_rows"] = static_cast<std::int64_t>(basis.block_rows);
  out["row_source"] = text(basis.row_source);
  return out;
}

// The block size analysis::ContrastRowSource picks for rows of one row per pair (no unpooled rows):
// every row in one block when two buffers hold them, else budget / (3 x 4 x D bytes) rows, at most
// kMaxStreamingBlockRows. The same blocks give the same float32 GEMMs, hence the same basis as the
// CLI for the same rows.
Eigen::Index block_rows_for(Eigen::Index rows, Eigen::Index dim, std::uint64_t memory) {
  const std::uint64_t row_bytes = sizeof(float) * static_cast<std::uint64_t>(dim);
  const auto whole_rows = static_cast<Eigen::Index>(memory / (2 * row_bytes));
  const auto stream_rows = static_cast<Eigen::Index>(memory / (3 * row_bytes));
  return rows <= whole_rows ? rows : std::max<Eigen::Index>(1, std::min(stream_rows, analysis::kMaxStreamingBlockRows));
}

py::dict basis(py::object rows_object, py::object pos_object, py::object neg_object, py::object pairs_object, int k, int oversampling,
               int power_iterations, std::uint64_t seed, int threads, std::uint64_t memory) {
  const analysis::BasisOptions options = basis_options(k, oversampling, power_iterations, seed, threads, memory);
  const bool given_rows = !rows_object.is_none(), given_sides = !pos_object.is_none() || !neg_object.is_none();
  if (given_rows == given_sides) throw py::value_error("basis: give either rows, or pos and neg (with optional pairs)");
  // The contrast rows d, row-major float32: given, or pos[i] - neg[j] per pair (the CLI's rows for a
  // dump without unpooled rows; analysis::contrastive_rows).
  FloatRows given;
  PairedRows paired;
  std::vector<float> differences;
  const float* data = nullptr;
  Eigen::Index n = 0, dim = 0;
  if (given_rows) {
    if (!pairs_object.is_none()) throw py::value_error("pairs: only with pos and neg");
    given = float_rows(rows_object, "rows");
    data = given.data, n = given.rows, dim = given.cols;
  } else {
    if (pos_object.is_none() || neg_object.is_none()) throw py::value_error("basis: give both pos and neg");
    paired = paired_rows(pos_object, neg_object, pairs_object);
    const FloatRows &pos = paired.pos, &neg = paired.neg;
    n = static_cast<Eigen::Index>(paired.pairing.pairs.size()), dim = pos.cols;
    differences.resize(static_cast<std::size_t>(n * dim));
    const analysis::PooledSlab slab{pos.data, pos.rows, neg.data, neg.rows, &paired.pairing.pairs, nullptr};
    analysis::contrastive_rows(slab, dim, differences.data());
    data = differences.data();
  }
  require_k_within(k, dim, given_rows ? "rows" : "pos and neg");
  analysis::SubspaceBasis result;
  bool non_finite = false;
  {
    py::gil_scoped_release release;
    DefaultFloatingPoint floating_point;
    const Eigen::Map<const wam::pca::RowMajorMatrixXf> rows(data, n, dim);
    // The mean row (the ActAdd vector) summed in double row by row, as ContrastRowSource sums it.
    Eigen::VectorXd sum = Eigen::VectorXd::Zero(dim);
    for (Eigen::Index r = 0; r < n; ++r) sum += rows.row(r).transpose().cast<double>();
    non_finite = !sum.allFinite();
    if (!non_finite) {
      const Eigen::Index block = block_rows_for(n, dim, options.memory_bytes);
      const wam::pca::MatrixRowBlockSource source(rows, block);
      result = analysis::describe_basis(wam::pca::randomized_svd(source, options.svd), sum / static_cast<double>(n));
      result.row_source = given_rows ? "rows" : "pooled";
      result.block_rows = block;
    }
  }
  if (non_finite) {
    if (given_rows) {
      require_finite(given);
    } else {
      require_finite(paired.pos);
      require_finite(paired.neg);
    }
    throw py::value_error("basis: a contrast row overflows float32 or holds a non-finite value; expected finite activations well below 1e38");
  }
  return basis_dict(result);
}

py::list basis_sweep(py::object paths_object, py::object perturbations, py::object tasks, py::object layers, py::object timesteps,
                     py::object layer_groups_object, bool pool_tasks, int k, int oversampling, int power_iterations, std::uint64_t seed,
                     int threads, std::uint64_t memory) {
  const analysis::BasisOptions options = basis_options(k, oversampling, power_iterations, seed, threads, memory);
  const auto paths = path_list(paths_object);
  const analysis::SweepSelection selection{name_list(perturbations, "perturbations"), name_list(tasks, "tasks"),
                                           value_list(layers, "layers"), number_list(timesteps, "timesteps")};
  // layer_groups: a sequence of layer sequences (the CLI's --layer-groups 0-9,10-19 is [range(10), range(10, 20)]).
  std::vector<std::vector<analysis::IndexRange>> layer_groups;
  if (!layer_groups_object.is_none()) {
    if (!selection.layers.empty()) throw py::value_error("layer_groups: give either layers or layer_groups, not both");
    for (py::handle group : layer_groups_object) {
      const auto layers = int_list(group, "layer_groups");
      if (layers.empty()) throw py::value_error("layer_groups: empty group");
      if (std::set<int>(layers.begin(), layers.end()).size() != layers.size())
        throw py::value_error("layer_groups: a group names a layer twice");
      layer_groups.emplace_back(layers.begin(), layers.end());
    }
    if (layer_groups.empty()) throw py::value_error("layer_groups: expected groups like [range(0, 10), range(10, 20)]");
  }
  std::vector<analysis::BasisJob> jobs;
  std::vector<analysis::SubspaceBasis> bases;
  {
    py::gil_scoped_release release;
    DefaultFloatingPoint floating_point;
    const auto dumps = io::DumpSet::open(paths);
    for (const auto& file : dumps.files()) require_k_within(k, file.dim, file.path);  // a C++ exception: no GIL needed
    jobs = analysis::plan_basis_jobs(dumps, analysis::select_task_groups(dumps, selection), layer_groups, pool_tasks);
    bases = analysis::run_basis_sweep(dumps, jobs, options);
  }
  py::list out;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    py::dict basis = basis_dict(bases[i]);
    basis["model"] = text(jobs[i].model);
    basis["perturbation"] = text(jobs[i].perturbation);
    basis["task"] = text(jobs[i].task_label);
    basis["layer_group"] = text(jobs[i].layer_label);
    basis["layers"] = numpy_array(std::vector<std::int64_t>(jobs[i].layers.begin(), jobs[i].layers.end()),
                                  {static_cast<py::ssize_t>(jobs[i].layers.size())});
    basis["timestep"] = jobs[i].timestep;
    out.append(basis);
  }
  return out;
}

}  // namespace

void add_basis_bindings(py::module_& m) {
  const analysis::BasisOptions d;
  m.def("basis", &basis, py::arg("rows") = py::none(), py::kw_only(), py::arg("pos") = py::none(), py::arg("neg") = py::none(),
        py::arg("pairs") = py::none(), py::arg("k") = d.svd.k, py::arg("oversampling") = d.svd.oversampling,
        py::arg("power_iterations") = d.svd.power_iterations, py::arg("seed") = d.svd.seed, py::arg("threads") = 1,
        py::arg("memory") = d.memory_bytes,
        "One rank-k steering subspace basis (README.md, 'basis') by the library's streaming randomized SVD of the\n"
        "contrast rows d: rows (n, D) given, or pos[i] - neg[j] for each pair (pairs as in separability()).\n"
        "float16 or float32. memory (bytes) sets the row blocks as the CLI's --memory does (same blocks, same basis).\n\n"
        "Returns a dict: V (D, k) float64 (the CLI's OUT.h5 stores it as float32), singular_values,\n"
        "explained_variance_cumulative, ez, vz, ez_norm, actadd (D), n_rows, rank, total_squared_norm, passes,\n"
        "block_rows, row_source. The GIL is released while it runs.");
  m.def("basis_sweep", &basis_sweep, py::arg("paths"), py::kw_only(), py::arg("perturbations") = py::none(),
        py::arg("tasks") = py::none(), py::arg("layers") = py::none(), py::arg("timesteps") = py::none(),
        py::arg("layer_groups") = py::none(), py::arg("pool_tasks") = false, py::arg("k") = d.svd.k,
        py::arg("oversampling") = d.svd.oversampling, py::arg("power_iterations") = d.svd.power_iterations,
        py::arg("seed") = d.svd.seed, py::arg("threads") = 1, py::arg("memory") = d.memory_bytes,
        "`wam-separability basis`: one basis per task (or pool_tasks) x layer (or layer group, e.g.\n"
        "[range(0, 10), range(10, 20)]) x timestep of the dumps, in the CLI's order. Each dict is basis()'s plus\n"
        "model, perturbation, task, layer_group, layers and timestep, as the CLI's OUT.h5 /bases/NNNN.");
}

}  // namespace wamsep
