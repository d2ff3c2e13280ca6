#pragma once
// Reads a plain CSV table (RFC 4180: the header row first, quoted fields may hold commas, quotes
// and line breaks; blank lines are skipped), such as the tool's own, into columns. A UTF-8 byte
// order mark before the header (spreadsheets write one) is skipped; a header naming a column twice
// is refused.
#include <map>
#include <string>
#include <vector>

namespace wam::io {

class CsvTable {
 public:
  // Throws InputError "FILE: line N: ..." on unreadable files or ragged rows.
  static CsvTable read(const std::string& path);

  std::size_t rows() const { return rows_.size(); }
  bool has(const std::string& column) const { return index_.count(column) > 0; }
  // Throws InputError naming the file and the missing column (and `purpose`).
  void require(const std::vector<std::string>& columns, const std::string& purpose) const;
  const std::string& text(std::size_t row, const std::string& column) const;
  // Throws InputError naming file, line and column when the cell is not a finite number.
  double number(std::size_t row, const std::string& column) const;
  // The same, also when the number is outside [low, high] or (whole) not an integer; `expected`
  // says what the column holds, for the message ("a p-value in [0, 1]").
  double number_in(std::size_t row, const std::string& column, double low, double high, const std::string& expected,
                   bool whole = false) const;
  std::size_t line(std::size_t row) const { return line_numbers_.at(row); }  // the file's line of a row
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::map<std::string, std::size_t> index_;
  std::vector<std::vector<std::string>> rows_;
  std::vector<std::size_t> line_numbers_;
};

}  // namespace wam::io
