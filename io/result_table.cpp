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

void ResultTable::add(const std::string& name, const std::string& description, std::vector<std::string> values) {
  check_rows(values.size(), name);
  columns_.push_back({name, description, std::move(values), 1});
}

void ResultTable::add(const std::string& name, const std::string& description, std::vector<std::int64_t> values) {
  check_rows(values.size(), name);
  columns_.push_back({name, description, std::move(values), 1});
}

void ResultTable::add(const std::string& name, const std::string& description, std::vector<double> values, std::size_t width) {
  check_rows(values.size() / width, name);
  columns_.push_back({name, description, std::move(values), width});
}

void ResultTable::add(const std::string& name, const std::string& description, std::vector<bool> values) {
  check_rows(values.size(), name);
  columns_.push_back({name, description, std::move(values), 1});
}

std::vector<std::string> csv_header(const ResultTable& table) {
  std::vector<std::string> header;
  for (const auto& column : table.columns())
    for (std::size_t k = 0; k < column.width; ++k)
      header.push_back(column.width == 1 ? column.name : fmt::format("{}_{}", column.name, k));
  return header;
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
        } else if constexpr (std::is_same_v<T, bool>) {
          out += values[row] ? "true" : "false";  // pandas reads a column of these as bool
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

std::string to_csv(const ResultTable& table, const std::string& run_id) {
  std::string text;
  bool first = true;
  auto header = csv_header(table);
  if (!run_id.empty()) header.push_back("run_id");
  for (const auto& name : header) {
    if (!first) text += ',';
    first = false;
    append_csv_field(text, name);
  }
  text += '\n';
  text.reserve(text.size() + text_size_guess(table) + table.rows() * (run_id.size() + 1));
  for (std::size_t row = 0; row < table.rows(); ++row) {
    first = true;
    for (const auto& column : table.columns())
      for (std::size_t k = 0; k < column.width; ++k) {
        if (!first) text += ',';
        first = false;
        append_cell(text, column, row, k);
      }
    if (!run_id.empty()) text += ',', append_csv_field(text, run_id);
    text += '\n';
  }
  return text;
}

namespace {

const char* type_name(const Column& column) {
  return std::visit(
      [](const auto& values) {
        using T = typename std::decay_t<decltype(values)>::value_type;
        if constexpr (std::is_same_v<T, std::string>) return "string";
        else if constexpr (std::is_same_v<T, bool>) return "boolean";
        else if constexpr (std::is_same_v<T, std::int64_t>) return "integer";
        else return "number";
      },
      column.values);
}

void describe_file(JsonWriter& json, const DescribedFile& file, bool with_run_id) {
  json.key(file.name).begin_object();
  if (file.format == DescribedFile::Format::hdf5) {
    json.field("format", "hdf5");
    json.field("description", "the options as root attributes (complete = TRUE written last), every dataset with a one-line "
                              "'description' attribute, matrices with an 'axes' attribute naming their label datasets");
    json.end_object();
    return;
  }
  json.field("format", "csv");
  json.field("description", "a plain table: header row first, fields holding a comma, a quote or a line break quoted (RFC 4180)");
  json.field("rows", static_cast<std::uint64_t>(file.table->rows()));
  json.key("columns").begin_array();
  const auto column_entry = [&](const std::string& name, const char* type, const std::string& description) {
    json.begin_object().field("name", name).field("type", type).field("description", description).end_object();
  };
  for (const auto& column : file.table->columns())
    for (std::size_t k = 0; k < column.width; ++k)
      column_entry(column.width == 1 ? column.name : fmt::format("{}_{}", column.name, k), type_name(column),
                   column.width == 1 ? column.description : fmt::format("{} (entry {} of {})", column.description, k, column.width));
  if (with_run_id) column_entry("run_id", "string", "the run id of the set of files this one belongs to (README, 'Outputs')");
  json.end_array().end_object();
}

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
            } else if constexpr (std::is_same_v<T, bool>) {
              json.value(static_cast<bool>(values[row]));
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

std::string to_json(const ResultTable* rows, const Metadata& metadata, const std::vector<DescribedFile>& files,
                    const std::string& table_name, const NamedTables& more) {
  JsonWriter json;
  std::size_t size = rows ? text_size_guess(*rows) : 0;
  for (const auto& [name, extra] : more) size += text_size_guess(*extra);
  json.reserve(2 * size);  // names and indentation on every field
  json.begin_object().key("options").begin_object();
  bool has_run_id = false;
  for (const auto& [key, value] : metadata) {
    json.key(key).value(value);
    has_run_id = has_run_id || key == "run_id";
  }
  json.end_object();
  if (!files.empty()) {
    json.key("files").begin_object();
    for (const auto& file : files) describe_file(json, file, has_run_id);
    json.end_object();
  }
  if (rows) {
    json.key(table_name);
    append_json_rows(json, *rows);
  }
  for (const auto& [name, extra] : more) {
    json.key(name);
    append_json_rows(json, *extra);
  }
  json.end_object();
  return std::move(json).str();
}

std::vector<char> to_hdf5_image(const std::string& path, const ResultTable& table, const Metadata& metadata,
                                const Hdf5Document* extras, const std::string& group) {
  Hdf5Document document;
  for (const auto& [key, value] : metadata) document.attribute("/", key, value);
  const std::string rows = "/" + group;
  document.group(rows);
  for (const auto& column : table.columns()) {
    std::vector<std::uint64_t> shape{table.rows()};
    if (column.width > 1) shape.push_back(column.width);
    std::visit([&](const auto& values) { document.dataset(rows, column.name, shape, values, column.description); }, column.values);
  }
  return hdf5_image(path, document, extras);
}

Hdf5Document array_document(std::vector<Array> arrays) {
  Hdf5Document document;
  for (auto& array : arrays)
    std::visit([&](auto& values) { document.dataset("/", array.name, array.shape, std::move(values), array.description); },
               array.values);
  return document;
}

}  // namespace wam::io
