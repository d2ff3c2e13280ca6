#pragma once
// A predictor's verdict threshold chosen on measured outcomes, and whether that choice carries to
// outcomes it was not chosen on (docs/method.md, "Thresholds fit on outcomes"). A predictor's own
// thresholds are set a priori; these say which threshold the outcomes at hand support, and how often
// a threshold fit on the other tasks (or perturbations) gets a held-out outcome right. Where no
// threshold beats calling every case "not steerable", the fit says so ("never") rather than print one.
#include <cstddef>
#include <string>
#include <vector>

namespace wam::analysis {

struct ThresholdFit {
  bool never = true;      // no threshold agrees more often than "not steerable" everywhere
  double threshold = 0;   // otherwise: steerable where the (oriented) value >= threshold
  std::size_t agree = 0;  // agreements on the outcomes it was fit on
  std::size_t n = 0;
};

// The threshold t maximising the agreement of (value >= t) with `measured`, over t at the values
// themselves. Ties go to "never", then to the highest t (the fewest steerable claims). `values` are
// oriented so that higher means more steerable (negate a predictor for which lower does). Throws
// std::invalid_argument on sizes that differ or a non-finite value.
ThresholdFit fit_threshold(const std::vector<double>& values, const std::vector<bool>& measured);

struct HeldOutAgreement {
  std::size_t agree = 0, n = 0;  // held-out outcomes judged right, of all outcomes
  std::size_t folds = 0;         // distinct groups (a fold each)
  std::size_t never_folds = 0;   // folds whose training outcomes supported no threshold
};

// Leave-one-group-out: each group's outcomes judged by fit_threshold on every other group's. One
// group (or none) gives no held-out test: folds <= 1, agree = n = 0.
HeldOutAgreement held_out_agreement(const std::vector<double>& values, const std::vector<bool>& measured,
                                    const std::vector<std::string>& groups);

}  // namespace wam::analysis
