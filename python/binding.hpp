#pragma once
// What the parts of the binding share: the conversions between numpy / Python objects and the
// library's types (array_conversion.cpp), the options and their checks (options.cpp), and the
// functions that add each part's bindings to the module (module.cpp calls them).
#include <cfenv>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "library.hpp"

namespace wamsep {

namespace py = pybind11;
namespace analysis = wam::analysis;
namespace io = wam::io;
using wam::Parameter;

// ---- array_conversion.cpp ----

// A 2-D float16 or float32 array as row-major float32 rows: a view of a C-contiguous float32 array
// (kept alive by `owner`), else a converted copy. float16 is widened as the dump reader widens it
// (Eigen::half to float, exact). Any other dtype, a shape other than 2-D, no rows or no columns:
// ValueError naming `name`.
struct FloatRows {
  FloatRows() = default;
  FloatRows(FloatRows&&) = default;  // move-only: `data` may point into `converted`
  FloatRows& operator=(FloatRows&&) = default;
  FloatRows(const FloatRows&) = delete;
  FloatRows& operator=(const FloatRows&) = delete;
  const float* data = nullptr;
  std::int64_t rows = 0, cols = 0;
  std::string name;
  std::vector<float> converted;
  py::object owner;
};
FloatRows float_rows(py::handle object, const std::string& name);
// ValueError naming the first non-finite value of `rows`, if there is one.
void require_finite(const FloatRows& rows);

// A (P, 2) integer array of (pos index, neg index) pairs, checked against n_pos / n_neg as the dump
// validator checks /pairs.
std::vector<std::pair<std::int64_t, std::int64_t>> pair_list(py::handle object, std::int64_t n_pos, std::int64_t n_neg);
// pos and neg of one task (same width D) and their pairs: the given (P, 2) array, else the CLI's
// pairing rule (data/FORMAT.md, "Pairing rule") as for a dump's task: by index when N+ = N-, else cyclic.
struct PairedRows {
  FloatRows pos, neg;
  analysis::Pairing pairing;
};
PairedRows paired_rows(py::handle pos_object, py::handle neg_object, py::handle pairs_object);
// A path (str or os.PathLike) or a sequence of them.
std::vector<std::string> path_list(py::handle object);
// None: all; a str: that one name; else a sequence of str.
std::vector<std::string> name_list(py::handle object, const char* option);
std::vector<int> int_list(py::handle object, const char* option);
// int_list as single values of a selection (each must be stored; no ranges).
inline std::vector<analysis::IndexRange> value_list(py::handle object, const char* option) {
  const auto values = int_list(object, option);
  return {values.begin(), values.end()};
}
std::vector<double> number_list(py::handle object, const char* option);

py::str text(const std::string& value);  // UTF-8, undecodable bytes kept as surrogates
py::array_t<double> numpy_vector(const Eigen::VectorXd& values);
py::array_t<double> numpy_matrix(const Eigen::MatrixXd& values);  // C order
py::array numpy_strings(const std::vector<std::string>& values);
template <class T>
py::array_t<T> numpy_array(const std::vector<T>& values, std::vector<py::ssize_t> shape) {
  py::array_t<T> out(shape);
  std::copy(values.begin(), values.end(), out.mutable_data());
  return out;
}
// One numpy array per column (width > 1: rows x width), named as in the CLI's OUT.h5 /rows.
py::dict table_dict(const io::ResultTable& table);
// Adds each array under its name, in its shape (the root datasets of the CLI's OUT.h5).
void add_arrays(py::dict& out, const std::vector<io::Array>& arrays);

// ---- options.cpp ----

// The metric options of the CLI's separability command, by keyword, with the library's defaults.
struct MetricArgs {
  analysis::MetricOptions metric;
  double alpha = analysis::kDefaultAlpha;
};
// Takes the metric keywords out of `kwargs` and checks them (check_options); TypeError for a
// keyword left over or a value of the wrong type.
MetricArgs take_metric_options(py::kwargs& kwargs, const char* function);
void reject_unknown(const py::kwargs& kwargs, const char* function);
// The keywords, their defaults and meaning, for the docstrings.
std::string metric_options_doc();
// ValueError naming the keyword for a value the CLI would refuse (its exit 2).
void check_options(const analysis::MetricOptions& options, double alpha);
void check_threads(int threads);
// The binding's keyword for a library parameter (the library's name where the binding has none).
const char* keyword_of(Parameter parameter);

// The numbers equal the CLI's under the default floating-point environment (round to nearest, no
// flush-to-zero / denormals-are-zero). A host process may have changed it (a library built with
// -ffast-math sets FTZ / DAZ when it loads), so each computation runs under the default, on its
// thread and on the threads it starts, and gives the caller's environment back.
class DefaultFloatingPoint {
 public:
  DefaultFloatingPoint() {
    std::fegetenv(&saved_);
    std::fesetenv(FE_DFL_ENV);
  }
  ~DefaultFloatingPoint() { std::fesetenv(&saved_); }
  DefaultFloatingPoint(const DefaultFloatingPoint&) = delete;
  DefaultFloatingPoint& operator=(const DefaultFloatingPoint&) = delete;

 private:
  std::fenv_t saved_;
};

// ---- the parts ----
void add_metric_bindings(py::module_& m);  // metric_bindings.cpp: separability, benjamini_hochberg
void add_sweep_bindings(py::module_& m);   // sweep_bindings.cpp: sweep, pairwise
void add_basis_bindings(py::module_& m);   // basis_bindings.cpp: basis, basis_sweep

}  // namespace wamsep
