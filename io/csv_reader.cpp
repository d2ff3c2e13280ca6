#include "io/csv_reader.hpp"

#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <fstream>

#include "wamsep/error.hpp"
#include "io/input_file.hpp"

namespace wam::io {
namespace {

// Splits one record that starts with `line`. A quoted field may hold line breaks (RFC 4180):
// then the record goes on over the next lines of `in`, counted in `line_number`.
std::vector<std::string> split_csv_record(std::string line, std::istream& in, std::size_t& line_number) {
  std::vector<std::string> cells(1);
  bool quoted = false;
  for (std::size_t i = 0;; ++i) {
    if (i == line.size()) {
      if (!quoted || !std::getline(in, line)) break;
      ++line_number;
      if (!cells.back().empty() && cells.back().back() == '\r') cells.back().pop_back();  // CRLF: one line break
      cells.back() += '\n';
      i = static_cast<std::size_t>(-1);
      continue;
    }
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') cells.back() += '"', ++i;
      else if (c == '"') quoted = false;
      else cells.back() += c;
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      cells.emplace_back();
    } else if (c != '\r') {
      cells.back() += c;
    }
  }
  return cells;
}

}  // namespace

CsvTable CsvTable::read(const std::string& path) {
  if (auto refusal = refuse_input_file(path, "a CSV file")) throw InputError(*refusal);  // before opening: a FIFO's blocks
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("{}: cannot open: no such file or unreadable", path));
  CsvTable table;
  table.path_ = path;
  std::string line;
  std::size_t number = 0;
  bool header = true;
  while (std::getline(in, line)) {
    ++number;
    if (number == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // a UTF-8 byte order mark
    if (line.empty() || line == "\r") continue;  // a blank line (pandas skips them too)
    const std::size_t first_line = number;
    auto cells = split_csv_record(std::move(line), in, number);
    if (header) {
      for (std::size_t i = 0; i < cells.size(); ++i)
        if (!table.index_.emplace(cells[i], i).second)
          throw InputError(fmt::format("{}: line {}: the header names column '{}' twice; expected each column once", path, first_line,
                                       cells[i]));
      header = false;
      continue;
    }
    if (cells.size() != table.index_.size())
      throw InputError(fmt::format("{}: line {}: {} fields, the header has {}", path, first_line, cells.size(), table.index_.size()));
    table.rows_.push_back(std::move(cells));
    table.line_numbers_.push_back(first_line);
  }
  if (header) throw InputError(fmt::format("{}: empty file; expected a header line", path));
  return table;
}

void CsvTable::require(const std::vector<std::string>& columns, const std::string& purpose) const {
  for (const auto& column : columns)
    if (!has(column))
      throw InputError(fmt::format("{}: missing column '{}'; {} needs columns {}", path_, column, purpose, fmt::join(columns, ", ")));
}

const std::string& CsvTable::text(std::size_t row, const std::string& column) const {
  return rows_.at(row).at(index_.at(column));
}

double CsvTable::number(std::size_t row, const std::string& column) const {
  const std::string& cell = text(row, column);
  std::size_t used = 0;
  double value = 0;
  try {
    value = std::stod(cell, &used);
  } catch (...) {
    used = 0;
  }
  if (used == 0 || used != cell.size() || !std::isfinite(value))
    throw InputError(fmt::format("{}: line {}: column '{}': '{}' is not a finite number", path_, line_numbers_[row], column, cell));
  return value;
}

double CsvTable::number_in(std::size_t row, const std::string& column, double low, double high, const std::string& expected,
                           bool whole) const {
  const double value = number(row, column);
  if (!(value >= low && value <= high) || (whole && value != std::floor(value)))
    throw InputError(fmt::format("{}: line {}: column '{}': '{}' is not {}", path_, line_numbers_[row], column, text(row, column), expected));
  return value;
}

}  // namespace wam::io
