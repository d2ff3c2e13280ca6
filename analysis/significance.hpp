#pragma once
// Permutation statistics: quantiles of a null sample, add-one p-values, the family-wise p-value
// of a best-of-many pick, and Benjamini-Hochberg q-values. Lower statistic = stronger effect
// (a hinge loss): "as extreme as observed" means a null value at or below it.
#include <cstddef>
#include <vector>

namespace wam::analysis {

// A null value counts as "at or below" the observed one within this (absolute) tolerance on the
// hinge loss: the SVM's optimum is certified to ~1e-7, so values closer than that are ties.
inline constexpr double kNullTieTolerance = 1e-9;

// The default significance level of every "beats chance" and "steerable" decision.
inline constexpr double kDefaultAlpha = 0.05;

// The q-quantile (0 <= q <= 1) with linear interpolation between order statistics (numpy's
// default method). NaN for an empty sample.
double quantile(std::vector<double> values, double q);

// (1 + #{null <= observed}) / (K + 1): never 0, exact in level under the null (Phipson & Smyth).
double permutation_p_value(const std::vector<double>& null, double observed);

// The null distribution of the best (lowest) of several cells' statistics: cells[c][j] is cell c's
// null value under relabelling j, the same relabelling in every cell; returns min_c cells[c][j].
std::vector<double> best_of_cells_null(const std::vector<const std::vector<double>*>& cells);

// Benjamini-Hochberg step-up q-values (adjusted p-values), in the order of `p`:
// q_(i) = min_{j >= i} min(1, m p_(j) / j). Throws std::invalid_argument naming the first entry
// that is NaN or outside [0, 1].
std::vector<double> benjamini_hochberg(const std::vector<double>& p);
// The same where NaN means "no p-value": those entries are left out of m and stay NaN; the others
// must be in [0, 1].
std::vector<double> benjamini_hochberg_of_given(const std::vector<double>& p);

}  // namespace wam::analysis
