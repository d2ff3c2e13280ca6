#include "analysis/significance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <fmt/format.h>

namespace wam::analysis {

double quantile(std::vector<double> values, double q) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const double position = q * static_cast<double>(values.size() - 1);
  const auto below = static_cast<std::size_t>(std::floor(position));
  const std::size_t above = std::min(below + 1, values.size() - 1);
  return values[below] + (position - static_cast<double>(below)) * (values[above] - values[below]);
}

double permutation_p_value(const std::vector<double>& null, double observed) {
  const auto as_extreme = std::count_if(null.begin(), null.end(), [&](double v) { return v <= observed + kNullTieTolerance; });
  return static_cast<double>(1 + as_extreme) / static_cast<double>(null.size() + 1);
}

std::vector<double> best_of_cells_null(const std::vector<const std::vector<double>*>& cells) {
  if (cells.empty()) return {};
  std::vector<double> best(*cells.front());
  for (const auto* cell : cells)
    for (std::size_t j = 0; j < best.size(); ++j) best[j] = std::min(best[j], (*cell)[j]);
  return best;
}

std::vector<double> benjamini_hochberg(const std::vector<double>& p) {
  for (std::size_t i = 0; i < p.size(); ++i)
    if (std::isnan(p[i])) throw std::invalid_argument(fmt::format("benjamini_hochberg: p[{}] is NaN; expected p-values in [0, 1]", i));
  return benjamini_hochberg_of_given(p);
}

std::vector<double> benjamini_hochberg_of_given(const std::vector<double>& p) {
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (std::isnan(p[i])) continue;
    if (!(p[i] >= 0.0 && p[i] <= 1.0))
      throw std::invalid_argument(fmt::format("benjamini_hochberg: p[{}] = {} is outside [0, 1]; expected p-values", i, p[i]));
    order.push_back(i);
  }
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return p[a] < p[b]; });
  std::vector<double> q(p.size(), std::numeric_limits<double>::quiet_NaN());
  const auto m = static_cast<double>(order.size());
  double running = 1.0;
  for (std::size_t r = order.size(); r-- > 0;) {
    running = std::min(running, m * p[order[r]] / static_cast<double>(r + 1));
    q[order[r]] = running;
  }
  return q;
}

}  // namespace wam::analysis
