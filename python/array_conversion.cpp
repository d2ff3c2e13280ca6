// numpy arrays and Python sequences in, numpy arrays and dicts out.
#include <Eigen/Core>
#include <bit>
#include <cmath>
#include <fmt/format.h>
#include <type_traits>
#include <variant>

#include "binding.hpp"
#include "io/half_to_float.hpp"

namespace wamsep {
namespace {

std::string shape_text(const py::array& array) {
  std::string text = "(";
  for (py::ssize_t i = 0; i < array.ndim(); ++i) text += (i ? ", " : "") + std::to_string(array.shape(i));
  return text + (array.ndim() == 1 ? ",)" : ")");
}

std::string dtype_text(const py::array& array) { return py::str(array.dtype()).cast<std::string>(); }

// '=' native, '|' not applicable, '<' little endian (numpy writes '=' for the native order).
bool native_order(const py::dtype& dtype) {
  const char order = dtype.byteorder();
  constexpr bool little = std::endian::native == std::endian::little;
  return order == '=' || order == '|' || (order == '<' && little) || (order == '>' && !little);
}

py::array as_array(py::handle object, const std::string& name) {
  if (object.is_none()) throw py::value_error(fmt::format("{}: expected an array, got None", name));
  py::array array = py::array::ensure(object);  // keeps the dtype (torch tensors and lists convert through numpy)
  if (!array) throw py::value_error(fmt::format("{}: expected an array, got {}", name, py::str(py::type::of(object)).cast<std::string>()));
  return array;
}

}  // namespace

FloatRows float_rows(py::handle object, const std::string& name) {
  py::array array = as_array(object, name);
  if (array.ndim() != 2)
    throw py::value_error(fmt::format("{}: expected a 2-D array (samples x D), got shape {}", name, shape_text(array)));
  const py::dtype dtype = array.dtype();
  const bool float16 = dtype.kind() == 'f' && dtype.itemsize() == 2, float32 = dtype.kind() == 'f' && dtype.itemsize() == 4;
  if (!(float16 || float32) || !native_order(dtype))
    throw py::value_error(fmt::format("{}: expected float16 or float32 values (what a dump holds), got {}; convert with "
                                      ".astype(numpy.float32)",
                                      name, dtype_text(array)));
  FloatRows rows;
  rows.name = name;
  rows.rows = array.shape(0);
  rows.cols = array.shape(1);
  if (rows.rows == 0) throw py::value_error(fmt::format("{}: no samples (shape {})", name, shape_text(array)));
  if (rows.cols == 0) throw py::value_error(fmt::format("{}: width D = 0 (shape {}); expected D >= 1", name, shape_text(array)));
  const auto n = static_cast<std::size_t>(rows.rows * rows.cols);
  if (float32) {
    // A C-contiguous float32 array is used in place; any other layout is copied (exactly) into one.
    auto contiguous = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(array);
    if (!contiguous) throw py::error_already_set();
    rows.data = contiguous.data();
    rows.owner = std::move(contiguous);
    return rows;
  }
  // float16: widened as the dump reader widens a float16 dump's values (the same floats).
  const py::array compact = py::module_::import("numpy").attr("ascontiguousarray")(array);
  rows.converted.resize(n);
  io::half_to_float(static_cast<const std::uint16_t*>(compact.data()), rows.converted.data(), n);
  rows.data = rows.converted.data();
  return rows;
}

void require_finite(const FloatRows& rows) {
  const std::int64_t n = rows.rows * rows.cols;
  for (std::int64_t i = 0; i < n; ++i)
    if (!std::isfinite(rows.data[i]))
      throw py::value_error(fmt::format("{}: non-finite value ({}) at sample {}, column {}; expected finite activations", rows.name,
                                        std::isnan(rows.data[i]) ? "NaN" : "Inf", i / rows.cols, i % rows.cols));
}

std::vector<std::pair<std::int64_t, std::int64_t>> pair_list(py::handle object, std::int64_t n_pos, std::int64_t n_neg) {
  const py::array array = as_array(object, "pairs");
  const char kind = array.dtype().kind();
  if ((kind != 'i' && kind != 'u') || array.ndim() != 2 || array.shape(1) != 2 || array.shape(0) == 0)
    throw py::value_error(fmt::format("pairs: expected integer pairs of shape (P, 2) with P >= 1, found {} {}", dtype_text(array),
                                      shape_text(array)));
  const auto values = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(array);
  if (!values) throw py::error_already_set();
  std::vector<std::pair<std::int64_t, std::int64_t>> pairs;
  const std::int64_t* v = values.data();
  for (py::ssize_t i = 0; i < array.shape(0); ++i) {
    const std::int64_t p = v[2 * i], n = v[2 * i + 1];
    // A uint64 above 2^63 wraps to a negative index here, and is refused with the others.
    if (p < 0 || p >= n_pos || n < 0 || n >= n_neg)
      throw py::value_error(fmt::format("pairs: pair {} = ({}, {}) is out of range: pos index must be < N+ = {}, neg index < N- = {}",
                                        i, p, n, n_pos, n_neg));
    pairs.emplace_back(p, n);
  }
  return pairs;
}

PairedRows paired_rows(py::handle pos_object, py::handle neg_object, py::handle pairs_object) {
  PairedRows paired;
  paired.pos = float_rows(pos_object, "pos");
  paired.neg = float_rows(neg_object, "neg");
  const FloatRows &pos = paired.pos, &neg = paired.neg;
  if (pos.cols != neg.cols)
    throw py::value_error(fmt::format("neg: width D = {} differs from D = {} of pos; expected the same activations", neg.cols, pos.cols));
  io::TaskEntry entry;
  entry.n_pos = pos.rows;
  entry.n_neg = neg.rows;
  entry.dim = pos.cols;
  if (!pairs_object.is_none()) entry.pairs = pair_list(pairs_object, pos.rows, neg.rows);
  paired.pairing = analysis::contrast_pairs(entry);
  return paired;
}

std::vector<std::string> path_list(py::handle object) {
  const py::object fspath = py::module_::import("os").attr("fspath");
  std::vector<std::string> paths;
  if (py::isinstance<py::str>(object) || py::hasattr(object, "__fspath__")) {
    paths.push_back(py::str(fspath(object)).cast<std::string>());
  } else if (py::isinstance<py::iterable>(object) && !py::isinstance<py::bytes>(object)) {
    for (py::handle item : object) paths.push_back(py::str(fspath(item)).cast<std::string>());
  } else {
    throw py::type_error("paths: expected a path (str or os.PathLike) or a sequence of paths");
  }
  if (paths.empty()) throw py::value_error("paths: no dump file given; expected one or more .h5 activation dumps");
  return paths;
}

std::vector<std::string> name_list(py::handle object, const char* option) {
  if (object.is_none()) return {};
  if (py::isinstance<py::str>(object)) return {object.cast<std::string>()};
  try {
    return object.cast<std::vector<std::string>>();
  } catch (const py::cast_error&) {
    throw py::type_error(fmt::format("{}: expected a name or a sequence of names (str)", option));
  }
}

std::vector<int> int_list(py::handle object, const char* option) {
  if (object.is_none()) return {};
  if (py::isinstance<py::int_>(object)) return {object.cast<int>()};
  try {
    return object.cast<std::vector<int>>();
  } catch (const py::cast_error&) {
    throw py::type_error(fmt::format("{}: expected an integer or a sequence of integers", option));
  }
}

std::vector<double> number_list(py::handle object, const char* option) {
  if (object.is_none()) return {};
  if (py::isinstance<py::float_>(object) || py::isinstance<py::int_>(object)) return {object.cast<double>()};
  try {
    return object.cast<std::vector<double>>();
  } catch (const py::cast_error&) {
    throw py::type_error(fmt::format("{}: expected a number or a sequence of numbers", option));
  }
}

py::str text(const std::string& value) {
  PyObject* decoded = PyUnicode_DecodeUTF8(value.data(), static_cast<Py_ssize_t>(value.size()), "surrogateescape");
  if (!decoded) throw py::error_already_set();
  return py::reinterpret_steal<py::str>(decoded);
}

py::array_t<double> numpy_vector(const Eigen::VectorXd& values) {
  py::array_t<double> out(values.size());
  std::copy(values.data(), values.data() + values.size(), out.mutable_data());
  return out;
}

py::array_t<double> numpy_matrix(const Eigen::MatrixXd& values) {
  py::array_t<double> out({values.rows(), values.cols()});
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(out.mutable_data(), values.rows(), values.cols()) =
      values;
  return out;
}

py::array numpy_strings(const std::vector<std::string>& values) {
  py::list items;
  for (const auto& value : values) items.append(text(value));
  return py::module_::import("numpy").attr("array")(items, py::arg("dtype") = "str");
}

py::dict table_dict(const io::ResultTable& table) {
  py::dict out;
  const auto rows = static_cast<py::ssize_t>(table.rows());
  for (const auto& column : table.columns()) {
    std::visit(
        [&](const auto& values) {
          using T = typename std::decay_t<decltype(values)>::value_type;
          if constexpr (std::is_same_v<T, std::string>) {
            out[text(column.name)] = numpy_strings(values);
          } else if constexpr (std::is_same_v<T, bool>) {
            py::array_t<bool> flags(rows);
            for (py::ssize_t r = 0; r < rows; ++r) flags.mutable_data()[r] = values[static_cast<std::size_t>(r)];
            out[text(column.name)] = flags;
          } else {
            std::vector<py::ssize_t> shape{rows};
            if (column.width > 1) shape.push_back(static_cast<py::ssize_t>(column.width));
            out[text(column.name)] = numpy_array(values, shape);
          }
        },
        column.values);
  }
  return out;
}

void add_arrays(py::dict& out, const std::vector<io::Array>& arrays) {
  for (const auto& array : arrays) {
    const std::vector<py::ssize_t> shape(array.shape.begin(), array.shape.end());
    std::visit([&](const auto& values) { out[text(array.name)] = numpy_array(values, shape); }, array.values);
  }
}

}  // namespace wamsep
