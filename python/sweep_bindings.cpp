// wamsep.sweep and wamsep.pairwise: the CLI's separability and pairwise sweeps over dump files.
#include <fmt/format.h>

#include "binding.hpp"

namespace wamsep {
namespace {

// What the selection keywords give, converted while the GIL is held.
struct Selection {
  std::vector<std::string> paths;
  analysis::SweepSelection selection;
  int threads = 1;
  bool drop_nonfinite = false;
};

Selection selection_of(py::object paths, py::object perturbations, py::object tasks, py::object layers, py::object timesteps,
                       int threads, bool drop_nonfinite) {
  check_threads(threads);
  return {path_list(paths),
          {name_list(perturbations, "perturbations"), name_list(tasks, "tasks"), value_list(layers, "layers"),
           number_list(timesteps, "timesteps")},
          threads,
          drop_nonfinite};
}

// The dumps opened and the task groups selected, as the CLI's metric commands do
// (cli/metric_options.cpp, MetricCliOptions::task_groups), with its warnings kept instead of printed.
// In-process, like the CLI's --trusted: there is no child process to contain a crash of HDF5.
struct OpenRun {
  io::DumpSet dumps;
  std::vector<analysis::TaskGroup> groups;
  std::vector<std::string> warnings;
  std::int64_t dropped_samples = 0;
};

OpenRun open_run(const Selection& s, int components) {
  OpenRun run{io::DumpSet::open(s.paths), {}, {}, 0};
  run.groups = analysis::select_task_groups(run.dumps, s.selection);
  for (const auto& file : run.dumps.files())
    if (file.dim < components)
      run.warnings.push_back(fmt::format("{}: D = {} is less than components = {}; its rows use {} principal direction{} (column "
                                         "'components')",
                                         file.path, file.dim, components, file.dim, file.dim == 1 ? "" : "s"));
  if (s.drop_nonfinite) run.dropped_samples = analysis::drop_non_finite_samples(run.dumps, run.groups);
  return run;
}

py::list text_list(const std::vector<std::string>& values) {
  py::list out;
  for (const auto& value : values) out.append(text(value));
  return out;
}

py::dict sweep(py::object paths, py::object perturbations, py::object tasks, py::object layers, py::object timesteps, int threads,
               bool drop_nonfinite, py::kwargs kwargs) {
  const MetricArgs args = take_metric_options(kwargs, "sweep");
  const Selection s = selection_of(paths, perturbations, tasks, layers, timesteps, threads, drop_nonfinite);
  io::ResultTable rows, summary;
  std::vector<io::Array> arrays;
  std::vector<std::string> warnings;
  std::int64_t dropped = 0;
  {
    py::gil_scoped_release release;
    DefaultFloatingPoint floating_point;
    OpenRun run = open_run(s, args.metric.pca.k);
    const auto sets = analysis::single_task_sets(run.groups);  // as `wam-separability separability`
    const auto results = analysis::run_metric_sweep(run.dumps, run.groups, sets, args.metric, s.threads);
    rows = analysis::sweep_table(run.dumps, run.groups, sets, results, args.alpha, analysis::TaskColumns::single);
    summary = analysis::summary_table(analysis::summarize_sets(run.dumps, run.groups, sets, results));
    arrays = analysis::sweep_point_arrays(results, args.metric.chance.keep_null_labels);
    warnings = std::move(run.warnings);
    for (auto& w : analysis::sweep_warnings(run.dumps, run.groups, sets, results, args.metric.pca.k)) warnings.push_back(std::move(w));
    dropped = run.dropped_samples;
  }
  py::dict out;
  out["rows"] = table_dict(rows);
  out["summary"] = table_dict(summary);
  add_arrays(out, arrays);
  out["warnings"] = text_list(warnings);
  out["dropped_samples"] = dropped;
  return out;
}

py::dict pairwise(py::object paths, py::object perturbations, py::object tasks, py::object layers, py::object timesteps, int threads,
                  bool drop_nonfinite, py::kwargs kwargs) {
  const MetricArgs args = take_metric_options(kwargs, "pairwise");
  const Selection s = selection_of(paths, perturbations, tasks, layers, timesteps, threads, drop_nonfinite);
  io::ResultTable rows;
  analysis::PairwiseRun pairs;
  std::vector<std::string> warnings;
  std::int64_t dropped = 0;
  {
    py::gil_scoped_release release;
    DefaultFloatingPoint floating_point;
    OpenRun run = open_run(s, args.metric.pca.k);
    pairs = analysis::run_pairwise(run.dumps, run.groups, args.metric, s.threads);
    rows = analysis::sweep_table(run.dumps, run.groups, pairs.sets, pairs.results, args.alpha, analysis::TaskColumns::pair);
    warnings = std::move(run.warnings);
    for (auto& w : analysis::sweep_warnings(run.dumps, run.groups, pairs.sets, pairs.results, args.metric.pca.k))
      warnings.push_back(std::move(w));
    dropped = run.dropped_samples;
  }
  py::list matrices;
  for (const auto& m : pairs.matrices) {
    // The arrays under /pairwise/<model>/<perturbation>/ of the CLI's OUT.h5, from the same schema
    // (analysis/pairwise_tables.hpp), and the argmin cells and pair counts that the file leaves out.
    py::dict matrix;
    matrix["model"] = text(m.model);
    matrix["perturbation"] = text(m.perturbation);
    for (const auto& array : analysis::pairwise_matrix_arrays(m)) {
      const auto& dataset = array.dataset;
      const std::vector<py::ssize_t> shape(dataset.shape.begin(), dataset.shape.end());
      std::visit(
          [&](const auto& values) {
            using T = typename std::decay_t<decltype(values)>::value_type;
            if constexpr (std::is_same_v<T, std::string>) matrix[text(dataset.name)] = numpy_strings(values);
            else if constexpr (std::is_same_v<T, double> || std::is_same_v<T, std::int64_t>) matrix[text(dataset.name)] = numpy_array(values, shape);
            else throw std::logic_error("pairwise: an array of an unexpected type: " + dataset.name);
          },
          dataset.values);
    }
    matrices.append(matrix);
  }
  py::dict out;
  out["rows"] = table_dict(rows);
  out["matrices"] = matrices;
  out["warnings"] = text_list(warnings);
  out["dropped_samples"] = dropped;
  return out;
}

const char* const kSelectionDoc =
    "paths: a dump (str or os.PathLike) or a sequence of dumps, opened in this process (as the CLI's --trusted).\n"
    "perturbations, tasks: a name or a sequence of names (default: all); layers: real layer indices; timesteps:\n"
    "timestep values (default: all stored). threads: worker threads (results identical for any number).\n"
    "drop_nonfinite: leave out every sample holding a NaN or Inf in a selected slab (and its pairs).\n\n";

}  // namespace

void add_sweep_bindings(py::module_& m) {
  m.def("sweep", &sweep, py::arg("paths"), py::kw_only(), py::arg("perturbations") = py::none(), py::arg("tasks") = py::none(),
        py::arg("layers") = py::none(), py::arg("timesteps") = py::none(), py::arg("threads") = 1, py::arg("drop_nonfinite") = false,
        (std::string("`wam-separability separability`: the metric per task x layer x timestep of the dumps.\n\n") +
         kSelectionDoc + metric_options_doc() +
         "\nReturns a dict: 'rows' (the CLI's OUT.h5 /rows and OUT.csv: one numpy array per column, (rows, k) for\n"
         "the vector columns), 'summary' (OUT_summary.csv's columns), the arrays of OUT.h5 ('points', 'labels',\n"
         "'point_offsets', 'null_hinge'; 'null_labels' and 'cv_fold' with save_null), 'warnings' (the lines the\n"
         "CLI prints) and 'dropped_samples'. Bit-identical to the CLI's outputs for the same options.")
            .c_str());
  m.def("pairwise", &pairwise, py::arg("paths"), py::kw_only(), py::arg("perturbations") = py::none(), py::arg("tasks") = py::none(),
        py::arg("layers") = py::none(), py::arg("timesteps") = py::none(), py::arg("threads") = 1, py::arg("drop_nonfinite") = false,
        (std::string("`wam-separability pairwise`: the metric on every task alone and every pair of tasks pooled.\n\n") +
         kSelectionDoc + metric_options_doc() +
         "\nReturns a dict: 'rows' (the CLI's pairwise OUT.csv / OUT.h5 /rows columns), 'matrices' (one dict per\n"
         "(model, perturbation): tasks, layers, timesteps, hinge [K, K, L, T], best_layer_hinge, best_layer_index,\n"
         "mean_hinge, best_cell_hinge, best_cell_layer, best_cell_timestep, n_pairs and, with permutations,\n"
         "best_cell_p, best_layer_p, mean_p), 'warnings' and 'dropped_samples'.")
            .c_str());
}

}  // namespace wamsep
