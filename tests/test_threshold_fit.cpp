#include <catch2/catch.hpp>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "analysis/threshold_fit.hpp"

using wam::analysis::fit_threshold;
using wam::analysis::held_out_agreement;

TEST_CASE("a threshold that separates the outcomes is found at the lowest steerable value", "[threshold_fit]") {
  const auto fit = fit_threshold({0.1, 0.9, 0.3, 0.7, 0.8}, {false, true, false, true, true});
  CHECK_FALSE(fit.never);
  CHECK(fit.threshold == 0.7);
  CHECK(fit.agree == 5);
  CHECK(fit.n == 5);
}

TEST_CASE("where no threshold beats 'not steerable' everywhere, the fit says never", "[threshold_fit]") {
  // The only steerable outcome has the lowest value: any threshold that catches it calls all steerable.
  const auto fit = fit_threshold({0.1, 0.9, 0.5, 0.7}, {true, false, false, false});
  CHECK(fit.never);
  CHECK(fit.agree == 3);
  // A tie with the constant verdict goes to the constant verdict: 0.8 gets 2/3 right, as "never" does.
  CHECK(fit_threshold({0.9, 0.8, 0.1}, {false, true, false}).never);
  // Between thresholds, a tie goes to the higher: 0.9 and 0.1 both get 3/4 right (never: 2/4).
  const auto tied = fit_threshold({0.9, 0.8, 0.1, 0.05}, {true, false, true, false});
  CHECK_FALSE(tied.never);
  CHECK(tied.threshold == 0.9);
  CHECK(tied.agree == 3);
}

TEST_CASE("equal values are called together, so a threshold never splits a tie", "[threshold_fit]") {
  const auto fit = fit_threshold({0.5, 0.5, 0.5, 0.2}, {true, true, false, false});
  CHECK_FALSE(fit.never);
  CHECK(fit.threshold == 0.5);
  CHECK(fit.agree == 3);
  CHECK(fit_threshold({}, {}).never);
  CHECK_THROWS_AS(fit_threshold({1.0}, {true, false}), std::invalid_argument);
  CHECK_THROWS_AS(fit_threshold({std::nan("")}, {true}), std::invalid_argument);
}

TEST_CASE("held-out agreement judges each group by a threshold fit on the other groups", "[threshold_fit]") {
  // Groups a and b share one rule (steerable above 0.5); group c's steerable outcome lies below it.
  const std::vector<double> values{0.9, 0.2, 0.8, 0.1, 0.3, 0.7};
  const std::vector<bool> measured{true, false, true, false, true, false};
  const std::vector<std::string> groups{"a", "a", "b", "b", "c", "c"};
  const auto out = held_out_agreement(values, measured, groups);
  CHECK(out.folds == 3);
  CHECK(out.n == 6);
  // By hand: fold a trains on b, c -> t = 0.8 (b's 0.8 right, c's 0.3 missed, 0.7 right: 3/4 vs never 2/4),
  // a's 0.9 steerable (right), 0.2 not (right); fold b trains on a, c -> t = 0.9: b's 0.8 not (wrong), 0.1 not (right);
  // fold c trains on a, b -> t = 0.8: c's 0.3 not (wrong), 0.7 not (right).
  CHECK(out.agree == 4);
  CHECK(out.never_folds == 0);
  CHECK(held_out_agreement({0.1, 0.2}, {true, false}, {"x", "x"}).n == 0);
  CHECK_THROWS_AS(held_out_agreement({0.1}, {true}, {"x", "y"}), std::invalid_argument);
}
