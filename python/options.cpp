// The metric options by keyword (the CLI's option names, the library's defaults) and their checks.
#include <climits>
#include <fmt/format.h>

#include "binding.hpp"

namespace wamsep {
namespace {

// Takes `name` out of kwargs; empty when absent.
py::object take(py::kwargs& kwargs, const char* name) {
  if (!kwargs.contains(name)) return {};
  py::object value = kwargs[name];
  if (PyDict_DelItemString(kwargs.ptr(), name) != 0) throw py::error_already_set();
  return value;
}

double take_number(py::kwargs& kwargs, const char* name, double fallback) {
  const py::object value = take(kwargs, name);
  if (!value) return fallback;
  if (py::isinstance<py::bool_>(value) || py::isinstance<py::str>(value))
    throw py::type_error(fmt::format("{}: expected a number, got {}", name, py::repr(value).cast<std::string>()));
  try {
    return value.cast<double>();
  } catch (const py::cast_error&) {
    throw py::type_error(fmt::format("{}: expected a number, got {}", name, py::repr(value).cast<std::string>()));
  }
}

// An integer (anything with __index__ but a bool) as a Python int; TypeError naming `name` otherwise.
py::int_ integer_index(const py::object& value, const char* name) {
  if (py::isinstance<py::bool_>(value) || !py::hasattr(value, "__index__"))
    throw py::type_error(fmt::format("{}: expected an integer, got {}", name, py::repr(value).cast<std::string>()));
  const py::int_ index = py::reinterpret_steal<py::int_>(PyNumber_Index(value.ptr()));
  if (!index) throw py::error_already_set();
  return index;
}

long long take_integer(py::kwargs& kwargs, const char* name, long long fallback) {
  const py::object value = take(kwargs, name);
  if (!value) return fallback;
  const py::int_ index = integer_index(value, name);
  int overflow = 0;
  const long long result = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
  if (overflow != 0) throw py::value_error(fmt::format("{}: {} is out of range", name, py::repr(value).cast<std::string>()));
  return result;
}

int take_int(py::kwargs& kwargs, const char* name, int fallback) {
  const long long value = take_integer(kwargs, name, fallback);
  if (value < INT_MIN || value > INT_MAX) throw py::value_error(fmt::format("{}: {} is out of range", name, value));
  return static_cast<int>(value);
}

std::uint64_t take_seed(py::kwargs& kwargs, const char* name, std::uint64_t fallback) {
  const py::object value = take(kwargs, name);
  if (!value) return fallback;
  const py::int_ index = integer_index(value, name);
  const unsigned long long result = PyLong_AsUnsignedLongLong(index.ptr());
  if (PyErr_Occurred()) {
    PyErr_Clear();
    throw py::value_error(fmt::format("{}: expected an integer in [0, 2^64 - 1], got {}", name, py::repr(value).cast<std::string>()));
  }
  return result;
}

bool take_bool(py::kwargs& kwargs, const char* name, bool fallback) {
  const py::object value = take(kwargs, name);
  if (!value) return fallback;
  const bool numpy_bool = py::isinstance(value, py::module_::import("numpy").attr("bool_"));
  if (!py::isinstance<py::bool_>(value) && !numpy_bool)
    throw py::type_error(fmt::format("{}: expected True or False, got {}", name, py::repr(value).cast<std::string>()));
  return value.cast<bool>();
}

std::string take_text(py::kwargs& kwargs, const char* name, const std::string& fallback) {
  const py::object value = take(kwargs, name);
  if (!value) return fallback;
  if (!py::isinstance<py::str>(value))
    throw py::type_error(fmt::format("{}: expected a str, got {}", name, py::repr(value).cast<std::string>()));
  return value.cast<std::string>();
}

}  // namespace

MetricArgs take_metric_options(py::kwargs& kwargs, const char* function) {
  MetricArgs args;  // the library's defaults
  auto& o = args.metric;
  o.pca.k = take_int(kwargs, "components", o.pca.k);
  o.pca.center = take_bool(kwargs, "center", o.pca.center);
  o.scaling = analysis::parse_point_scaling(take_text(kwargs, "scale", analysis::point_scaling_name(o.scaling)));
  o.svm.C = take_number(kwargs, "C", o.svm.C);
  o.svm.tolerance = take_number(kwargs, "svm_tolerance", o.svm.tolerance);
  o.svm.max_iterations = take_int(kwargs, "max_iterations", o.svm.max_iterations);
  o.chance.permutations = take_int(kwargs, "permutations", o.chance.permutations);
  o.chance.cv_folds = take_int(kwargs, "cv", o.chance.cv_folds);
  o.chance.seed = take_seed(kwargs, "seed", o.chance.seed);
  o.chance.keep_null_labels = take_bool(kwargs, "save_null", o.chance.keep_null_labels);
  args.alpha = take_number(kwargs, "alpha", args.alpha);
  reject_unknown(kwargs, function);
  check_options(args.metric, args.alpha);
  return args;
}

void reject_unknown(const py::kwargs& kwargs, const char* function) {
  for (const auto& item : kwargs)
    throw py::type_error(fmt::format("{}() got an unexpected keyword argument '{}'", function, py::str(item.first).cast<std::string>()));
}

std::string metric_options_doc() {
  const MetricArgs d;
  const auto& o = d.metric;
  const auto number = [](double value) { return py::repr(py::float_(value)).cast<std::string>(); };
  const auto flag = [](bool value) { return std::string(value ? "True" : "False"); };
  const std::vector<std::pair<std::string, std::string>> options = {
      {fmt::format("components={}", o.pca.k), "principal directions k, 1 to 16 (a narrower input uses D)"},
      {"center=" + flag(o.pca.center), "textbook PCA: subtract the mean contrastive direction first"},
      {fmt::format("scale='{}'", analysis::point_scaling_name(o.scaling)), "scaling of the projected points: 'rms', 'standardize' or 'none'"},
      {"C=" + number(o.svm.C), fmt::format("SVM regularisation constant, in (0, {:g}]", wam::svm::kMaxExactC)},
      {"svm_tolerance=" + number(o.svm.tolerance), "relative duality gap at which the SVM stops, in (0, 0.1]"},
      {fmt::format("max_iterations={}", o.svm.max_iterations), "SVM iteration limit (not a CLI option)"},
      {fmt::format("permutations={}", o.chance.permutations), "relabelled copies per row for the chance level and p-values (0: none)"},
      {fmt::format("cv={}", o.chance.cv_folds), "F-fold held-out loss over pairs (0: none; 5 is a good choice)"},
      {fmt::format("seed={}", o.chance.seed), "seed of the permutations and the CV folds"},
      {"save_null=" + flag(o.chance.keep_null_labels), "also return every permutation's labels (null_labels) and the folds (cv_fold)"},
      {"alpha=" + number(d.alpha), "significance level of beats_chance"}};
  std::string doc = "Metric options (keywords: the CLI's separability options, with its defaults):\n";
  for (const auto& [option, meaning] : options) doc += fmt::format("  {:<24}{}\n", option, meaning);
  return doc;
}

// The library checks its own options (check_metric_options, check_basis_options: a ParameterError
// that the module's translator names by keyword, keyword_of); alpha and threads are not fields
// of them, and are checked here with the CLI's ranges.
void check_options(const analysis::MetricOptions& o, double alpha) {
  analysis::check_metric_options(o);
  if (!(alpha > 0) || !(alpha < 1)) throw py::value_error(fmt::format("alpha: expected a number in (0, 1), got {}", alpha));
}

void check_threads(int threads) {
  if (threads < 1 || threads > 256) throw py::value_error(fmt::format("threads: expected 1 to 256, got {}", threads));
}

const char* keyword_of(Parameter parameter) {
  // parameter_name where the binding has no keyword of its own.
  switch (parameter) {
    case Parameter::selection_perturbations: return "perturbations";
    case Parameter::selection_tasks: return "tasks";
    case Parameter::selection_layers: return "layers";
    case Parameter::selection_timesteps: return "timesteps";
    case Parameter::selection_timestep_indices: return parameter_name(parameter);
    case Parameter::metric_scaling: return "scale";
    case Parameter::metric_components: return "components";
    case Parameter::metric_C: return "C";
    case Parameter::metric_tolerance: return "svm_tolerance";
    case Parameter::metric_max_iterations: return "max_iterations";
    case Parameter::metric_permutations: return "permutations";
    case Parameter::metric_cv_folds: return "cv";
    case Parameter::metric_memory_bytes: return "memory";
    case Parameter::pair_summary: return "summary";
    case Parameter::link_rule: return "rule";
    case Parameter::basis_k: return "k";
    case Parameter::basis_oversampling: return "oversampling";
    case Parameter::basis_power_iterations: return "power_iterations";
    case Parameter::basis_threads: return "threads";
    case Parameter::basis_memory_bytes: return "memory";
    case Parameter::basis_layer_groups: return "layer_groups";
    case Parameter::synth_model: return parameter_name(parameter);
    case Parameter::synth_module: return parameter_name(parameter);
    case Parameter::synth_perturbations: return parameter_name(parameter);
    case Parameter::synth_tasks: return parameter_name(parameter);
    case Parameter::synth_layers: return parameter_name(parameter);
    case Parameter::synth_timesteps: return parameter_name(parameter);
    case Parameter::synth_pairs: return parameter_name(parameter);
    case Parameter::synth_dim: return parameter_name(parameter);
    case Parameter::synth_rows: return parameter_name(parameter);
    case Parameter::synth_groups: return parameter_name(parameter);
    case Parameter::synth_strength: return parameter_name(parameter);
    case Parameter::synth_dtype: return parameter_name(parameter);
    case Parameter::dump_dtype: return parameter_name(parameter);
    case Parameter::lqr_r_init: return parameter_name(parameter);
    case Parameter::lqr_r_final: return parameter_name(parameter);
    case Parameter::lqr_tau_r: return parameter_name(parameter);
    case Parameter::lqr_chunks: return parameter_name(parameter);
    case Parameter::lqr_q: return parameter_name(parameter);
    case Parameter::lqr_q_feature: return parameter_name(parameter);
    case Parameter::lqr_q_terminal: return parameter_name(parameter);
    case Parameter::lqr_lambda: return parameter_name(parameter);
    case Parameter::lqr_setpoint: return parameter_name(parameter);
    case Parameter::lqr_control: return parameter_name(parameter);
  }
  return parameter_name(parameter);
}

}  // namespace wamsep
