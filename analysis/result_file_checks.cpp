#include "analysis/result_file_checks.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "io/printable_text.hpp"

namespace wam::analysis {

InputError file_error(const std::string& path, const std::string& object, const std::string& what) {
  return InputError(io::printable(fmt::format("{}: {}: {}", path, object, what)));
}

std::string shape_text(const std::vector<std::uint64_t>& shape) {
  std::string text;
  for (auto n : shape) text += (text.empty() ? "" : " x ") + std::to_string(n);
  return text.empty() ? "a scalar" : text;
}

bool same_timestep(double a, double b) { return std::abs(a - b) <= 1e-6 * std::max({1.0, std::abs(a), std::abs(b)}); }

std::string root_object(const char* name) { return std::string("/") + name; }

Eigen::MatrixXd matrix_at(const std::vector<double>& values, std::size_t offset, Eigen::Index rows, Eigen::Index cols) {
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index j = 0; j < cols; ++j) m(i, j) = values[offset + static_cast<std::size_t>(i * cols + j)];
  return m;
}

void check_finite(const io::NumericArray& array, const std::string& path, const std::string& object) {
  for (double v : array.values)
    if (!std::isfinite(v)) throw file_error(path, object, "holds a value that is not finite");
}

void check_complete(const io::Hdf5Reader& file, bool required, const char* what) {
  const auto complete = file.boolean_attribute("/", "complete");
  if (complete && *complete) return;
  if (!complete && !required) return;
  throw file_error(file.path(), "/", complete ? fmt::format("attribute complete = FALSE: the {} was not finished", what)
                                              : fmt::format("no attribute 'complete': not a finished {}", what));
}

std::vector<int> layer_indices(const io::NumericArray& array, const std::string& path, const std::string& object, std::uint64_t at_least,
                               const char* expected) {
  if (array.shape.size() != 1 || array.shape[0] < at_least)
    throw file_error(path, object, fmt::format("is {}; expected {}", shape_text(array.shape), expected));
  std::vector<int> layers;
  for (double v : array.values) {
    if (v != std::floor(v) || v < 0 || v > 1e6) throw file_error(path, object, "holds a value that is not a layer index");
    layers.push_back(static_cast<int>(v));
  }
  return layers;
}

}  // namespace wam::analysis
