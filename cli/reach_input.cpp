#include "cli/reach_input.hpp"

#include <fmt/format.h>
#include <set>
#include <tuple>

#include "io/csv_reader.hpp"
#include "io/printable_text.hpp"
#include "io/reach_format.hpp"
#include "wamsep/error.hpp"

namespace wam::cli {

namespace names = io::reach_format::names;

std::vector<analysis::ReachMeasure> read_reach(const std::string& path) {
  const auto csv = io::CsvTable::read(path);
  csv.require({names::model, names::perturbation, names::source_task, names::task, names::layer, names::timesteps, names::gamma,
               names::pairs, names::reach, names::reach_low, names::reach_high, names::clean_change, names::clean_change_low,
               names::clean_change_high},
              "--reach (wamsep.write_reach_table's columns)");
  std::vector<analysis::ReachMeasure> measures;
  std::set<std::tuple<std::string, std::string, std::string, std::string, int>> seen;
  for (std::size_t r = 0; r < csv.rows(); ++r) {
    analysis::ReachMeasure m;
    m.model = csv.text(r, names::model), m.perturbation = csv.text(r, names::perturbation);
    m.source_task = csv.text(r, names::source_task), m.task = csv.text(r, names::task);
    m.layer = static_cast<int>(csv.number_in(r, names::layer, 0, 1e9, "a block index", true));
    m.timesteps = csv.text(r, names::timesteps);
    m.gamma = csv.number(r, names::gamma);
    m.pairs = static_cast<std::int64_t>(csv.number_in(r, names::pairs, 1, 1e12, "a count of pairs >= 1", true));
    if (csv.has(names::action_error)) {
      m.action_error_known = true;
      m.action_error = csv.number_in(r, names::action_error, 0, 1e12, "a mean action error >= 0");
      m.no_action_error = m.action_error == 0;
    }
    if (m.no_action_error) {
      for (const char* column : {names::reach, names::reach_low, names::reach_high, names::clean_change, names::clean_change_low,
                                 names::clean_change_high})
        if (!csv.text(r, column).empty())
          throw InputError(fmt::format("{}: line {}: column '{}': expected empty where action_error is 0 (no error to divide by), got '{}'",
                                       path, csv.line(r), column, io::printable(csv.text(r, column))));
    } else {
      // reach = 1 - residual / error can be below -1 when the steer makes the actions much worse
      m.reach = csv.number_in(r, names::reach, -1e12, 1, "a reach <= 1");
      m.reach_low = csv.number_in(r, names::reach_low, -1e12, 1, "a reach <= 1");
      m.reach_high = csv.number_in(r, names::reach_high, -1e12, 1, "a reach <= 1");
      m.clean_change = csv.number_in(r, names::clean_change, 0, 1e12, "a clean change >= 0");
      m.clean_change_low = csv.number_in(r, names::clean_change_low, 0, 1e12, "a clean change >= 0");
      m.clean_change_high = csv.number_in(r, names::clean_change_high, 0, 1e12, "a clean change >= 0");
      if (!(m.reach_low <= m.reach && m.reach <= m.reach_high) || !(m.clean_change_low <= m.clean_change && m.clean_change <= m.clean_change_high))
        throw InputError(fmt::format("{}: line {}: expected reach_low <= reach <= reach_high and the same for clean_change, got {} <= {} <= {} "
                                     "and {} <= {} <= {}",
                                     path, csv.line(r), m.reach_low, m.reach, m.reach_high, m.clean_change_low, m.clean_change,
                                     m.clean_change_high));
    }
    if (!seen.insert({m.model, m.perturbation, m.source_task, m.task, m.layer}).second)
      throw InputError(fmt::format("{}: line {}: the steer of model '{}', perturbation '{}', {} -> {} at layer {} is measured twice", path,
                                   csv.line(r), io::printable(m.model), io::printable(m.perturbation), io::printable(m.source_task),
                                   io::printable(m.task), m.layer));
    measures.push_back(std::move(m));
  }
  return measures;
}

}  // namespace wam::cli
