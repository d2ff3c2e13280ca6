#pragma once
// The schema of an output table: one entry per column (name, description, and a getter that reads
// the column's cell from a row of the results, whose return type is the column's type). The CSV,
// JSON and HDF5 writers get the table built from it (build_table), and the Python binding builds
// its dicts from the same entries, so that a column is named, described and computed in one place.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "io/result_table.hpp"

namespace wam::analysis {

template <class Row>
struct ColumnSpec {
  // A vector getter makes a column of `width` cells per row (io::Column::width), the row's own
  // values first and zeros after them.
  using Getter = std::variant<std::string (*)(const Row&), std::int64_t (*)(const Row&), double (*)(const Row&),
                              bool (*)(const Row&), Eigen::VectorXd (*)(const Row&)>;
  std::string name, description;
  Getter get;
};
template <class Row>
using TableSchema = std::vector<ColumnSpec<Row>>;

// `values` padded with zeros to `width` cells, appended to `cells`.
inline void append_padded(std::vector<double>& cells, const Eigen::VectorXd& values, std::size_t width) {
  for (Eigen::Index i = 0; i < values.size(); ++i) cells.push_back(values[i]);
  cells.insert(cells.end(), width - static_cast<std::size_t>(values.size()), 0.0);
}

// The table of `rows` under `schema`, its columns added to `table` in the schema's order; `width`:
// the cells per row of the vector columns.
template <class Row>
io::ResultTable build_table(const TableSchema<Row>& schema, const std::vector<Row>& rows, std::size_t width = 1,
                            io::ResultTable table = {}) {
  for (const auto& column : schema)
    std::visit(
        [&](auto get) {
          using T = std::decay_t<decltype(get(rows.front()))>;
          if constexpr (std::is_same_v<T, Eigen::VectorXd>) {
            std::vector<double> cells;
            cells.reserve(rows.size() * width);
            for (const auto& row : rows) append_padded(cells, get(row), width);
            table.add(column.name, column.description, std::move(cells), width);
          } else {
            std::vector<T> cells;
            cells.reserve(rows.size());
            for (const auto& row : rows) cells.push_back(get(row));
            table.add(column.name, column.description, std::move(cells));
          }
        },
        column.get);
  return table;
}

}  // namespace wam::analysis
