#include "analysis/threshold_fit.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <numeric>
#include <stdexcept>

namespace wam::analysis {

ThresholdFit fit_threshold(const std::vector<double>& values, const std::vector<bool>& measured) {
  if (values.size() != measured.size())
    throw std::invalid_argument(fmt::format("fit_threshold: {} values for {} outcomes", values.size(), measured.size()));
  for (double v : values)
    if (!std::isfinite(v)) throw std::invalid_argument(fmt::format("fit_threshold: a value is not finite ({})", v));
  const std::size_t n = values.size();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return values[a] > values[b]; });
  // "never": every case not steerable, right wherever the outcome is not measured steerable.
  const std::size_t positives = static_cast<std::size_t>(std::count(measured.begin(), measured.end(), true));
  ThresholdFit best{true, 0, n - positives, n};
  // Lowering t past a run of equal values calls them all steerable: +1 for each measured, -1 for each not.
  std::ptrdiff_t agree = static_cast<std::ptrdiff_t>(n - positives);
  for (std::size_t i = 0; i < n;) {
    const double t = values[order[i]];
    for (; i < n && values[order[i]] == t; ++i) agree += measured[order[i]] ? 1 : -1;
    if (agree > static_cast<std::ptrdiff_t>(best.agree)) best = {false, t, static_cast<std::size_t>(agree), n};
  }
  return best;
}

HeldOutAgreement held_out_agreement(const std::vector<double>& values, const std::vector<bool>& measured,
                                    const std::vector<std::string>& groups) {
  if (groups.size() != values.size())
    throw std::invalid_argument(fmt::format("held_out_agreement: {} groups for {} values", groups.size(), values.size()));
  std::vector<std::string> names = groups;
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  HeldOutAgreement out;
  out.folds = names.size();
  if (names.size() < 2) return out;
  for (const auto& held : names) {
    std::vector<double> train_values;
    std::vector<bool> train_measured;
    for (std::size_t i = 0; i < values.size(); ++i)
      if (groups[i] != held) train_values.push_back(values[i]), train_measured.push_back(measured[i]);
    const auto fit = fit_threshold(train_values, train_measured);
    out.never_folds += fit.never;
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (groups[i] != held) continue;
      const bool steerable = !fit.never && values[i] >= fit.threshold;
      out.agree += steerable == measured[i];
      ++out.n;
    }
  }
  return out;
}

}  // namespace wam::analysis
