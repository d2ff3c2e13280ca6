#include "wamsep/steerability.hpp"

#include <algorithm>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <fmt/format.h>
#include <numeric>

#include "analysis/significance.hpp"
#include "analysis/sweep_warnings.hpp"
#include "wamsep/error.hpp"

namespace wam::analysis {
namespace {

double pearson(const std::vector<double>& x, const std::vector<double>& y) {
  const double n = static_cast<double>(x.size());
  const double mx = std::accumulate(x.begin(), x.end(), 0.0) / n, my = std::accumulate(y.begin(), y.end(), 0.0) / n;
  double sxy = 0, sxx = 0, syy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxy += (x[i] - mx) * (y[i] - my);
    sxx += (x[i] - mx) * (x[i] - mx);
    syy += (y[i] - my) * (y[i] - my);
  }
  return sxy / std::sqrt(sxx * syy);
}

// Least squares y = a + b x over all points except `skip` (none when skip >= n).
std::pair<double, double> fit_line(const std::vector<double>& x, const std::vector<double>& y, std::size_t skip) {
  double n = 0, mx = 0, my = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (i != skip) mx += x[i], my += y[i], ++n;
  mx /= n;
  my /= n;
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (i != skip) sxy += (x[i] - mx) * (y[i] - my), sxx += (x[i] - mx) * (x[i] - mx);
  const double slope = sxx > 0 ? sxy / sxx : 0.0;
  return {my - slope * mx, slope};
}

// Two-sided p-value of a correlation coefficient r of n points against 0 (Student's t, n - 2 df).
double correlation_p_value(double r, std::size_t n) {
  if (std::abs(r) >= 1) return 0.0;
  const double df = static_cast<double>(n) - 2;
  const double t = std::abs(r) * std::sqrt(df / ((1 - r) * (1 + r)));
  return 2 * boost::math::cdf(boost::math::complement(boost::math::students_t(df), t));
}

bool has_spread(const std::vector<double>& v) { return std::adjacent_find(v.begin(), v.end(), std::not_equal_to<>()) != v.end(); }

}  // namespace

std::vector<double> average_ranks(const std::vector<double>& values) {
  std::vector<std::size_t> order(values.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return values[a] < values[b]; });
  std::vector<double> ranks(values.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j + 1 < order.size() && values[order[j + 1]] == values[order[i]]) ++j;
    const double rank = 0.5 * static_cast<double>(i + j) + 1.0;
    for (std::size_t k = i; k <= j; ++k) ranks[order[k]] = rank;
    i = j + 1;
  }
  return ranks;
}

CorrelationReport correlate(const std::vector<double>& hinge, const std::vector<double>& gain) {
  if (hinge.size() != gain.size() || hinge.size() < 3)
    throw InputError(fmt::format("{} matched (hinge loss, steering gain) pairs; at least 3 are needed for a "
                                 "correlation and a leave-one-out error",
                                 std::min(hinge.size(), gain.size())));
  if (!has_spread(hinge) || !has_spread(gain))
    throw InputError("the hinge losses or the steering gains are all equal; a correlation is undefined");
  CorrelationReport report;
  report.n = hinge.size();
  report.pearson_r = pearson(hinge, gain);
  report.spearman_rho = pearson(average_ranks(hinge), average_ranks(gain));
  report.pearson_p = correlation_p_value(report.pearson_r, report.n);
  report.spearman_p = correlation_p_value(report.spearman_rho, report.n);
  std::tie(report.intercept, report.slope) = fit_line(hinge, gain, hinge.size());
  double squared = 0, absolute = 0;
  for (std::size_t i = 0; i < hinge.size(); ++i) {
    const auto [a, b] = fit_line(hinge, gain, i);
    const double error = gain[i] - (a + b * hinge[i]);
    squared += error * error;
    absolute += std::abs(error);
  }
  report.loo_rmse = std::sqrt(squared / static_cast<double>(hinge.size()));
  report.loo_mean_abs = absolute / static_cast<double>(hinge.size());
  return report;
}

std::string correlation_caveat(const CorrelationReport& report, double alpha) {
  std::string text;
  if (report.n < kFewOutcomes)
    text = fmt::format("only {} cases (< {}): one case moves r a lot, and its p-value rests on normality", report.n, kFewOutcomes);
  if (report.pearson_p > alpha)
    text += fmt::format("{}p = {:.3g} > {}: an r this size arises by chance", text.empty() ? "" : "; ", report.pearson_p, alpha);
  return text;
}

std::vector<GroupPrediction> predict_groups(const std::vector<SteeringCase>& cases, double threshold, double alpha) {
  std::vector<GroupPrediction> predictions;
  for (const auto& c : cases) {
    auto it = std::find_if(predictions.begin(), predictions.end(), [&](const GroupPrediction& p) {
      return p.model == c.model && p.perturbation == c.perturbation && p.source_task == c.source_task;
    });
    if (it == predictions.end()) {
      GroupPrediction group;
      group.model = c.model;
      group.perturbation = c.perturbation;
      group.source_task = c.source_task;
      group.p_value = 0;
      group.min_pairs = c.n_pairs;
      predictions.push_back(std::move(group));
      it = predictions.end() - 1;
    }
    it->targets.push_back(c.target_task);
    it->mean_hinge += c.hinge_loss;
    it->max_hinge = std::max(it->max_hinge, c.hinge_loss);
    it->p_value = std::isnan(c.p_value) || std::isnan(it->p_value) ? std::numeric_limits<double>::quiet_NaN()
                                                                    : std::max(it->p_value, c.p_value);
    it->min_pairs = c.n_pairs < 0 || it->min_pairs < 0 ? -1 : std::min(it->min_pairs, c.n_pairs);
  }
  std::vector<double> p;
  for (auto& g : predictions) {
    g.mean_hinge /= static_cast<double>(g.targets.size());
    p.push_back(g.p_value);
  }
  const std::vector<double> q = benjamini_hochberg_of_given(p);  // NaN: a group without a p-value (no p_value in --cases)
  for (std::size_t i = 0; i < predictions.size(); ++i) {
    auto& g = predictions[i];
    g.q_value = q[i];
    const bool low = g.mean_hinge <= threshold;
    if (g.min_pairs >= 0 && g.min_pairs < kFewPairs) {
      g.verdict = "undetermined (too few pairs)";
      g.reason = fmt::format("{} pairs < {}: the loss of so few points is optimistic and its null too coarse", g.min_pairs, kFewPairs);
    } else if (std::isnan(g.q_value)) {
      g.verdict = low ? "undetermined" : "not steerable";
      g.reason = low ? "no p-value (run with --permutations > 0, or give p_value in --cases)"
                     : fmt::format("mean pooled loss {:.3f} > threshold {}", g.mean_hinge, threshold);
    } else if (!low) {
      g.verdict = "not steerable";
      g.reason = fmt::format("mean pooled loss {:.3f} > threshold {}", g.mean_hinge, threshold);
    } else if (g.q_value > alpha) {
      g.verdict = "not steerable";
      g.reason = fmt::format("not distinguishable from chance (q = {:.3g} > alpha {})", g.q_value, alpha);
    } else {
      g.verdict = "steerable";
      g.steerable = true;
      g.reason = fmt::format("mean pooled loss {:.3f} <= {}, q = {:.3g} <= {}", g.mean_hinge, threshold, g.q_value, alpha);
    }
  }
  return predictions;
}

namespace {

// Success rates are counts over episodes; a difference of two such rates that equals the threshold
// exactly (0.6 - 0.4 against 0.2) may land one ulp below it in binary.
constexpr double kRateRounding = 1e-12;

// Wilson's score interval of a success rate over n trials.
std::pair<double, double> wilson(double rate, double n, double z) {
  const double z2 = z * z, centre = (rate + z2 / (2 * n)) / (1 + z2 / n);
  const double half = z / (1 + z2 / n) * std::sqrt(rate * (1 - rate) / n + z2 / (4 * n * n));
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

}  // namespace

GainInterval gain_interval(double success_steered, double n_steered, double success_unsteered, double n_unsteered, double z) {
  const double gain = success_steered - success_unsteered;
  if (!(n_steered > 0) || !(n_unsteered > 0)) return {gain, gain};
  const auto [ls, us] = wilson(success_steered, n_steered, z);
  const auto [lu, uu] = wilson(success_unsteered, n_unsteered, z);
  return {gain - std::hypot(success_steered - ls, uu - success_unsteered),
          gain + std::hypot(us - success_steered, success_unsteered - lu)};
}

bool measured_steerable(const Outcome& outcome, double threshold) {
  const double gain = outcome.success_steered - outcome.success_unsteered;
  if (!(gain >= threshold - kRateRounding)) return false;
  return !(outcome.n_trials > 0) || gain_interval(outcome.success_steered, outcome.n_trials, outcome.success_unsteered, outcome.n_trials).low > 0;
}

bool has_room_to_gain(const Outcome& outcome, double threshold) {
  return 1.0 - outcome.success_unsteered >= threshold - kRateRounding;
}

}  // namespace wam::analysis
