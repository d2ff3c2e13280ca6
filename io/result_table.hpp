#pragma once
// A columnar result table with the options that produced it, written as CSV, JSON or HDF5 with
// the same numbers (doubles in shortest round-trip form). Knows nothing of what the columns mean.
#include <cstdint>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace wam::io {

struct Column {
  std::string name;
  std::variant<std::vector<std::string>, std::vector<std::int64_t>, std::vector<double>> values;
  std::size_t width = 1;  // > 1: a fixed-length vector per row, stored row-major (CSV: name_0, name_1, ...)
};

// Extra arrays stored only in HDF5 (e.g. per-row projected points), row-major.
struct Array {
  std::string name;
  std::vector<std::uint64_t> shape;
  std::variant<std::vector<float>, std::vector<double>, std::vector<std::int64_t>> values;
};

using Metadata = std::vector<std::pair<std::string, std::string>>;  // option name -> value, in order

class ResultTable {
 public:
  void add(const std::string& name, std::vector<std::string> values);
  void add(const std::string& name, std::vector<std::int64_t> values);
  void add(const std::string& name, std::vector<double> values, std::size_t width = 1);
  std::size_t rows() const { return rows_; }
  const std::vector<Column>& columns() const { return columns_; }

 private:
  void check_rows(std::size_t rows, const std::string& name);
  std::vector<Column> columns_;
  std::size_t rows_ = 0;
};

std::string format_number(double value);  // shortest round-trip; never "nan" (throws)
// Throws std::logic_error naming the column if a number is not finite: a check to make before
// writing a table's files at once, so that none of them is written.
void require_finite(const ResultTable& table);
std::string to_csv(const ResultTable& table, const Metadata& metadata);
// Further tables of the same document, each an array of row objects under its name after the first.
using NamedTables = std::vector<std::pair<std::string, const ResultTable*>>;
std::string to_json(const ResultTable& table, const Metadata& metadata, const std::string& table_name = "rows",
                    const NamedTables& more = {});

// The HDF5 file's bytes, built in memory (MemoryHdf5File): columns become datasets under
// /<group>, metadata root attributes, arrays datasets under /. `name` is for messages.
// Files are written as members of an OutputSet (io/output_set.hpp).
std::vector<char> to_hdf5_image(const std::string& name, const ResultTable& table, const Metadata& metadata,
                                const std::vector<Array>& arrays = {}, const std::string& group = "rows");

}  // namespace wam::io
