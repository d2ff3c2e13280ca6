#include "io/result_table.hpp"

#include <cmath>
#include <fmt/format.h>
#include <iterator>
#include <string_view>

#include "wamsep/error.hpp"
#include "io/hdf5_document.hpp"
#include "io/json_writer.hpp"
#include "io/printable_text.hpp"

namespace wam::io {

void ResultTable::check_rows(std::size_t rows, const std::string& name) {
  if (!columns_.empty() && rows != rows_)
    throw std::logic_error(fmt::format("result column '{}' has {} rows, the table {}", name, rows, rows_));
  rows_ = rows;
}

void ResultTable::add(const std::string& name, std::vector<std::string> values) {
  check_rows(values.size(), name);
  columns_.push_back({name, std::move(values), 1});
}

void ResultTable::add(const std::string& name, std::vector<std::int64_t> values) {
  check_rows(values.size(), name);
  columns_.push_back({name, std::move(values), 1});
}

void ResultTable::add(const std::string& name, std::vector<double> values, std::size_t width) {
  check_rows(values.size() / width, name);
  columns_.push_back({name, std::move(values), width});
}

void require_finite(const ResultTable& table) {
  for (const auto& column : table.columns())
    if (const auto* values = std::get_if<std::vector<double>>(&column.values))
      for (double value : *values)
        if (!std::isfinite(value))
          throw std::logic_error(fmt::format("a non-finite number reached column '{}' of a result table", column.name));
}

namespace {

// Shortest round-trip text of a finite value, appended to out; a non-finite one is a bug upstream.
void append_number(std::string& out, double value) {
  if (!std::isfinite(value)) throw std::logic_error("a non-finite number reached a result table");
  fmt::format_to(std::back_inserter(out), "{}", value);
}

}  // namespace

std::string format_number(double value) {
  std::string text;
  append_number(text, value);
  return text;
}

namespace {

// RFC 4180: a field holding a comma, a quote or a line break is quoted, its quotes doubled.
void append_csv_field(std::string& out, const std::string& text) {
  if (text.find_first_of(",\"\r\n") == std::string::npos) {
    out += text;
    return;
  }
  out += '"';
  for (char c : text) out += c == '"' ? std::string_view("\"\"") : std::string_view(&c, 1);
  out += '"';
}

void append_cell(std::string& out, const Column& column, std::size_t row, std::size_t k) {
  std::visit(
      [&](const auto& values) {
        using T = typename std::decay_t<decltype(values)>::value_type;
        if constexpr (std::is_same_v<T, std::string>) {
          append_csv_field(out, values[row]);
        } else if constexpr (std::is_same_v<T, double>) {
          append_number(out, values[row * column.width + k]);
        } else {
          fmt::format_to(std::back_inserter(out), "{}", values[row]);
        }
      },
      column.values);
}

// A generous guess at a table's text size, so that the output string grows without copies.
std::size_t text_size_guess(const ResultTable& table) {
  std::size_t cells = 0;
  for (const auto& column : table.columns()) cells += column.width;
  return 4096 + table.rows() * cells * 28;
}

}  // namespace

std::string to_csv(const ResultTable& table, const Metadata& metadata) {
  std::string text;
  // A comment line each: an option's value (a path, a task name) is shown through printable.
  for (const auto& [key, value] : metadata) text += fmt::format("# {} = {}\n", key, printable(value));
  std::vector<std::string> header;
  for (const auto& column : table.columns())
    for (std::size_t k = 0; k < column.width; ++k)
      header.push_back(column.width == 1 ? column.name : fmt::format("{}_{}", column.name, k));
  text += fmt::format("{}\n", fmt::join(header, ","));
  text.reserve(text.size() + text_size_guess(table));
  for (std::size_t row = 0; row < table.rows(); ++row) {
    bool first = true;
    for (const auto& column : table.columns())
      for (std::size_t k = 0; k < column.width; ++k) {
        if (!first) text += ',';
        first = false;
        append_cell(text, column, row, k);
      }
    text += '\n';
  }
  return text;
}

namespace {

void append_json_rows(JsonWriter& json, const ResultTable& table) {
  json.begin_array();
  for (std::size_t row = 0; row < table.rows(); ++row) {
    json.begin_object();
    for (const auto& column : table.columns()) {
      json.key(column.name);
      std::visit(
          [&](const auto& values) {
            using T = typename std::decay_t<decltype(values)>::value_type;
            if constexpr (std::is_same_v<T, double>) {
              if (column.width == 1) {
                json.value(values[row]);
              } else {
                json.begin_array();
                for (std::size_t k = 0; k < column.width; ++k) json.value(values[row * column.width + k]);
                json.end_array();
              }
            } else {
              json.value(values[row]);
            }
          },
          column.values);
    }
    json.end_object();
  }
  json.end_array();
}

}  // namespace

std::string to_json(const ResultTable& table, const Metadata& metadata, const std::string& table_name, const NamedTables& more) {
  JsonWriter json;
  std::size_t size = text_size_guess(table);
  for (const auto& [name, extra] : more) size += text_size_guess(*extra);
  json.reserve(2 * size);  // names and indentation on every field
  json.begin_object().key("options").begin_object();
  for (const auto& [key, value] : metadata) json.field(key, value);
  json.end_object().key(table_name);
  append_json_rows(json, table);
  for (const auto& [name, extra] : more) {
    json.key(name);
    append_json_rows(json, *extra);
  }
  json.end_object();
  return std::move(json).str();
}

std::vector<char> to_hdf5_image(const std::string& path, const ResultTable& table, const Metadata& metadata,
                                const std::vector<Array>& arrays, const std::string& group) {
  Hdf5Document document;
  for (const auto& [key, value] : metadata) document.attribute("/", key, value);
  const std::string rows = "/" + group;
  document.group(rows);
  for (const auto& column : table.columns()) {
    std::vector<std::uint64_t> shape{table.rows()};
    if (column.width > 1) shape.push_back(column.width);
    std::visit([&](const auto& values) { document.dataset(rows, column.name, shape, values); }, column.values);
  }
  for (const auto& array : arrays)
    std::visit([&](const auto& values) { document.dataset("/", array.name, array.shape, values); }, array.values);
  return hdf5_image(path, document);
}

}  // namespace wam::io
