#pragma once
// A columnar result table, written as CSV (a plain RFC 4180 table: header row first), JSON or
// HDF5 with the same numbers (doubles in shortest round-trip form). Every column carries a
// one-line description (JSON's "files" entry, HDF5's `description` attribute). Knows nothing of
// what the columns mean.
#include <cstdint>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "io/hdf5_document.hpp"
#include "io/value.hpp"

namespace wam::io {

struct Column {
  std::string name, description;
  // Booleans: CSV true / false, JSON true / false, HDF5 the enum boolean (io/value.hpp).
  std::variant<std::vector<std::string>, std::vector<std::int64_t>, std::vector<double>, std::vector<bool>> values;
  std::size_t width = 1;  // > 1: a fixed-length vector per row, stored row-major (CSV: name_0, name_1, ...)
};

// Extra arrays stored only in HDF5 (e.g. per-row projected points), row-major, under /.
struct Array {
  std::string name;
  std::vector<std::uint64_t> shape;
  std::variant<std::vector<float>, std::vector<double>, std::vector<std::int64_t>> values;
  std::string description;
};

class ResultTable {
 public:
  void add(const std::string& name, const std::string& description, std::vector<std::string> values);
  void add(const std::string& name, const std::string& description, std::vector<std::int64_t> values);
  void add(const std::string& name, const std::string& description, std::vector<double> values, std::size_t width = 1);
  void add(const std::string& name, const std::string& description, std::vector<bool> values);
  std::size_t rows() const { return rows_; }
  const std::vector<Column>& columns() const { return columns_; }

 private:
  void check_rows(std::size_t rows, const std::string& name);
  std::vector<Column> columns_;
  std::size_t rows_ = 0;
};

// The CSV header's names: a column of width k gives name_0 ... name_{k-1}.
std::vector<std::string> csv_header(const ResultTable& table);

std::string format_number(double value);  // shortest round-trip; never "nan" (throws)
// Throws std::logic_error naming the column if a number is not finite: a check to make before
// writing a table's files at once, so that none of them is written.
void require_finite(const ResultTable& table);
// The header row, then one row per table row; with a run id, a last column `run_id` holding it
// (the same in every file of one output set: README, "Outputs").
std::string to_csv(const ResultTable& table, const std::string& run_id = "");

// A file of an output set that a JSON document describes: its name (without folder) and, for a
// CSV, the table behind it.
struct DescribedFile {
  std::string name;
  enum class Format { csv, hdf5 } format;
  const ResultTable* table = nullptr;
};
// {"options": {...typed}, "files": {NAME: {"format", "description", "columns": [{"name", "type",
// "description"}, ...]}, ...}, TABLE_NAME: [one object per row]} (no rows without a table).
// Further tables of the same document, each an array of row objects under its name after the first.
using NamedTables = std::vector<std::pair<std::string, const ResultTable*>>;
std::string to_json(const ResultTable* table, const Metadata& metadata, const std::vector<DescribedFile>& files = {},
                    const std::string& table_name = "rows", const NamedTables& more = {});

// The HDF5 file's bytes, built in memory (MemoryHdf5File): metadata as root attributes, columns
// as datasets under /<group> with their descriptions, then the datasets and groups of `extras`
// (arrays, matrices). `name` is for messages. Files are written as members of an OutputSet
// (io/output_set.hpp).
std::vector<char> to_hdf5_image(const std::string& name, const ResultTable& table, const Metadata& metadata,
                                const Hdf5Document* extras = nullptr, const std::string& group = "rows");
// The arrays as datasets under /, moved in.
Hdf5Document array_document(std::vector<Array> arrays);

}  // namespace wam::io
