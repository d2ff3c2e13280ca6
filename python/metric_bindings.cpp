// wamsep.separability: the metric on one task's pos / neg arrays; wamsep.benjamini_hochberg.
#include <fmt/format.h>
#include <string_view>

#include "binding.hpp"

namespace wamsep {
namespace {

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
  // The sweeps seed a task set's permutations and folds by its names (analysis/metric_sweep.cpp):
  // model, perturbation and each task, joined by newlines.
  std::uint64_t key = 0;
  if (!names_object.is_none()) {
    const auto names = name_list(names_object, "names");
    std::string joined;
    for (std::size_t i = 0; i < names.size(); ++i) joined += (i ? "\n" : "") + names[i];
    key = analysis::stream_key(joined);
  }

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

  // The columns of the CLI's row (analysis/sweep_table.cpp, sweep_table), for this one row: w is
  // padded with zeros to min(k, D) directions like explained_variance_ratio, and q_value is the
  // Benjamini-Hochberg value over this one row (= p_value).
  const auto width = static_cast<Eigen::Index>(std::max<Eigen::Index>(r.explained_variance_ratio.size(), 1));
  Eigen::VectorXd explained = Eigen::VectorXd::Zero(width), w = Eigen::VectorXd::Zero(width);
  explained.head(r.explained_variance_ratio.size()) = r.explained_variance_ratio;
  w.head(r.svm.w.size()) = r.svm.w;
  py::dict out;
  out["n_pos"] = r.n_pos;
  out["n_neg"] = r.n_neg;
  out["n_pairs"] = r.n_pairs;
  out["pairing"] = analysis::pairing_name(pairing.rule);
  out["hinge_loss"] = r.svm.mean_hinge;
  out["accuracy"] = r.svm.accuracy;
  out["svm_objective"] = r.svm.objective;
  out["svm_iterations"] = static_cast<std::int64_t>(r.svm.iterations);
  out["svm_converged"] = static_cast<std::int64_t>(r.svm.converged ? 1 : 0);
  out["svm_duality_gap"] = r.svm.duality_gap;
  out["explained_variance_ratio"] = numpy_vector(explained);
  out["cos_pc1_mean_difference"] = r.cos_pc1_mean_difference;
  out["w"] = numpy_vector(w);
  out["b"] = r.svm.b;
  out["point_scale"] = r.scale;
  out["pca_rank"] = static_cast<std::int64_t>(r.pca_rank);
  out["components"] = static_cast<std::int64_t>(r.components);
  out["pca_method"] = wam::pca::pca_method_name(r.pca_method);
  const bool has_null = !r.null_hinge.empty();
  if (has_null) {
    const double q = analysis::benjamini_hochberg({r.p_value}).front();
    out["null"] = analysis::null_kind_name(r.null_kind);
    out["null_hinge_median"] = r.null_median;
    out["null_hinge_q05"] = r.null_q05;
    out["p_value"] = r.p_value;
    out["q_value"] = q;
    out["beats_chance"] = static_cast<std::int64_t>(q <= args.alpha ? 1 : 0);
  }
  if (!r.cv_fold.empty()) {
    out["cv_hinge_loss"] = r.cv_hinge;
    out["cv_accuracy"] = r.cv_accuracy;
  }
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
