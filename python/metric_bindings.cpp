// wamsep.separability: the metric on one task's pos / neg arrays; wamsep.benjamini_hochberg.
#include <fmt/format.h>
#include <string_view>

#include "binding.hpp"

namespace wamsep {
namespace {

// One cell of a sweep row as Python gives it: a str, an int (booleans as 0 / 1), a float, or a
// float64 array of `width` for a vector column.
py::object row_cell(const analysis::ColumnSpec<analysis::SweepRow>::Getter& getter, const analysis::SweepRow& row, Eigen::Index width) {
  return std::visit(
      [&](auto get) -> py::object {
        using T = std::decay_t<decltype(get(row))>;
        if constexpr (std::is_same_v<T, std::string>) return text(get(row));
        else if constexpr (std::is_same_v<T, bool>) return py::int_(std::int64_t{get(row) ? 1 : 0});
        else if constexpr (std::is_same_v<T, Eigen::VectorXd>) {
          Eigen::VectorXd padded = Eigen::VectorXd::Zero(width);
          const Eigen::VectorXd values = get(row);
          padded.head(values.size()) = values;
          return numpy_vector(padded);
        } else return py::cast(get(row));
      },
      getter);
}

// pos and neg must not alias the same memory that changes while the GIL is released: they are
// read-only here, and a caller that writes them from another thread meanwhile gets what numpy's
// own GIL-free functions give.
py::dict separability(py::object pos_object, py::object neg_object, py::object pairs_object, py::object names_object,
                      py::kwargs kwargs) {
  const MetricArgs args = take_metric_options(kwargs, "separability");
  const PairedRows paired = paired_rows(pos_object, neg_object, pairs_object);
  const FloatRows &pos = paired.pos, &neg = paired.neg;
  const analysis::Pairing& pairing = paired.pairing;
  if (args.metric.chance.cv_folds > 0 && pairing.pairs.size() < 2)
    throw py::value_error(fmt::format("cv: {} pair{} to use; the held-out loss needs at least 2 (use cv=0)", pairing.pairs.size(),
                                      pairing.pairs.size() == 1 ? "" : "s"));
  // The sweeps' key of a task set's permutations and folds: its names (model, perturbation, task).
  const std::uint64_t key = names_object.is_none() ? 0 : analysis::task_set_key(name_list(names_object, "names"));

  analysis::MetricResult r;
  bool non_finite = false;
  {
    py::gil_scoped_release release;
    DefaultFloatingPoint floating_point;
    const std::vector<analysis::PooledSlab> sets{{pos.data, pos.rows, neg.data, neg.rows, &pairing.pairs, nullptr}};
    analysis::MetricWorkspace workspace;
    try {
      r = analysis::measure_separability(sets, pos.cols, args.metric, workspace, key);
    } catch (const analysis::NonFiniteInput&) {
      non_finite = true;  // named below, with the GIL
    }
  }
  if (non_finite) {
    require_finite(pos);
    require_finite(neg);
    throw py::value_error("pos, neg: a contrastive direction pos - neg overflows float32; expected activations well below 1e38");
  }

  // The columns of the CLI's row, from its schema (analysis/sweep_table.hpp, sweep_row_schema) without
  // the cell's identity: w and explained_variance_ratio padded with zeros to min(k, D) directions,
  // booleans as 0 / 1, q_value the Benjamini-Hochberg value over this one row (= p_value).
  const auto width = static_cast<Eigen::Index>(std::max<Eigen::Index>(r.explained_variance_ratio.size(), 1));
  const bool has_null = !r.null_hinge.empty();
  analysis::SweepRow row;
  row.result = &r;
  row.pairing = analysis::pairing_name(pairing.rule);
  if (has_null) row.q_value = analysis::benjamini_hochberg({r.p_value}).front(), row.beats_chance = row.q_value <= args.alpha;
  py::dict out;
  for (const auto& column : analysis::sweep_row_schema(analysis::TaskColumns::single, false, has_null, !r.cv_fold.empty()))
    out[text(column.name)] = row_cell(column.get, row, width);
  // The arrays of the CLI's OUT.h5 for this row: points padded to the same width, labels, nulls.
  const auto n_points = static_cast<py::ssize_t>(r.points.rows());
  py::array_t<float> points({n_points, static_cast<py::ssize_t>(width)});
  Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> padded(points.mutable_data(), n_points, width);
  padded.setZero();
  padded.leftCols(r.points.cols()) = r.points;
  out["points"] = points;
  out["labels"] = numpy_array(std::vector<std::int64_t>(r.labels.begin(), r.labels.end()), {n_points});
  if (has_null) {
    out["null_hinge"] = numpy_array(r.null_hinge, {static_cast<py::ssize_t>(r.null_hinge.size())});
    if (!r.null_labels.empty())
      out["null_labels"] = numpy_array(std::vector<std::int64_t>(r.null_labels.begin(), r.null_labels.end()),
                                       {static_cast<py::ssize_t>(r.null_hinge.size()), n_points});
  }
  // m = mean_k d_k in all D dimensions (the paired-contrast statistics' vector, float32).
  out["contrast_mean"] = numpy_array(std::vector<float>(r.contrast.mean.data(), r.contrast.mean.data() + r.contrast.mean.size()),
                                     {static_cast<py::ssize_t>(r.contrast.mean.size())});
  if (!r.cv_fold.empty())
    out["cv_fold"] = numpy_array(std::vector<std::int64_t>(r.cv_fold.begin(), r.cv_fold.end()), {n_points});
  return out;
}

py::array_t<double> benjamini_hochberg(const py::array_t<double, py::array::c_style | py::array::forcecast>& p) {
  if (p.ndim() != 1) throw py::value_error("p: expected a 1-D array of p-values");
  const std::vector<double> q = analysis::benjamini_hochberg(std::vector<double>(p.data(), p.data() + p.size()));
  return numpy_array(q, {static_cast<py::ssize_t>(q.size())});
}

}  // namespace

void add_metric_bindings(py::module_& m) {
  m.def("separability", &separability, py::arg("pos"), py::arg("neg"), py::arg("pairs") = py::none(), py::kw_only(),
        py::arg("names") = py::none(),
        (std::string(
             "The separability metric (README.md, 'The separability metric') of one task at one (layer, timestep).\n\n"
             "pos: (N+, D) and neg: (N-, D) float16 or float32 arrays (float16 widened as the dump reader does).\n"
             "pairs: optional (P, 2) integer array of (pos index, neg index); default: the CLI's pairing rule for a\n"
             "dump without /pairs (by index if N+ = N-, else cyclic).\n"
             "names: optional (model, perturbation, task) that seed the permutations and CV folds as the sweeps seed\n"
             "that task's; with them the result equals the sweep's row for that (layer, timestep). Default: key 0.\n\n") +
         metric_options_doc() +
         "\nReturns a dict: every column of a CLI separability row (same names, same values; q_value over this one\n"
         "row, i.e. p_value) and the arrays behind it: points (N+ + N-, min(k, D)) float32, labels, null_hinge (K),\n"
         "null_labels (K, N+ + N-) with save_null, cv_fold with cv. The GIL is released while it runs.")
            .c_str());
  m.def("benjamini_hochberg", &benjamini_hochberg, py::arg("p"),
        "Benjamini-Hochberg q-values of a sequence of p-values in [0, 1] (ValueError for NaN or outside), in their order: the q_value\n"
        "column of a sweep over those rows.");
}

}  // namespace wamsep
